// The MPI task farm beyond one machine (bench/README.md, "MPI task farm (issue 16)"): the
// scheduler itself (resos::TaskFarm) driven by a discrete-event simulation in which each
// packing takes the time recorded in an estimate's JSON, for P ranks.
//
//   bench_farm RESULT.json [--repeat R] [--ranks 4,16,64,256] [--no-ahead]
//
// R > the file's repetitions repeats its recorded repetitions in turn. Model of what the JSON
// does not hold: a packing run with another target than its own (ahead of its bound) takes the
// recorded time if the fraction was packed (it jams below both targets: the same path), else
// the mean time of the fully packed fractions; a rank told the bound of a fraction that was
// aborted stops once its run passes it, at the recorded time of the aborted run at the earliest.
#include <algorithm>
#include <cstdio>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "io/json_file.hpp"
#include "resos/task_farm.hpp"

using namespace resos;
using json = nlohmann::json;

namespace {

struct Recorded {
  FractionOutcome o;   // the recorded terms and results
  double seconds = 0;  // its packing time
};

// The recorded estimate as a FarmMethod: the skip/abort rule applied to the recorded terms.
class RecordedMethod final : public FarmMethod {
 public:
  RecordedMethod(const json& j, int repetitions) : repetitions_(repetitions) {
    options_.skip = j.at("skip").get<bool>();
    options_.skip_bound = j.at("skip_bound").get<double>();
    const int recorded = j.at("repetitions_count").get<int>();
    std::vector<std::vector<Recorded>> reps(static_cast<std::size_t>(recorded));
    double full = 0;
    int full_count = 0;
    for (const auto& f : j.at("fractions")) {
      Recorded r;
      r.o.fraction = f.at("fraction").get<int>();
      r.o.weight = f.at("weight").get<double>(), r.o.volume = f.at("volume").get<double>();
      r.o.v_active = f.at("v_active").get<double>(), r.o.v_boundary = f.at("v_boundary").get<double>();
      r.o.target_density = f.at("target_density").get<double>(), r.o.container = f.at("container").get<double>();
      const std::string status = f.at("status").get<std::string>();
      r.o.status = status == "packed" ? FractionStatus::packed : status == "aborted" ? FractionStatus::aborted : FractionStatus::skipped;
      r.o.local_density = f.at("local_density").is_null() ? 0.0 : f.at("local_density").get<double>();
      r.seconds = status == "skipped" ? 0.0 : f.at("seconds").get<double>();
      if (status == "packed") full += r.seconds, ++full_count;
      reps[static_cast<std::size_t>(f.at("repetition").get<int>())].push_back(r);
    }
    full_seconds_ = full_count > 0 ? full / full_count : 0.0;
    for (int r = 0; r < repetitions; ++r) record_.push_back(reps[static_cast<std::size_t>(r % recorded)]);
  }

  Need need(int r, int pos, const ChainState& before, bool) override {
    const FractionOutcome& o = at(r, pos).o;
    FractionTask t;
    t.position = pos, t.container_before = before.container_before, t.volume_before = before.volume_before, t.skip_bound = before.skip_bound;
    const FractionNeed n = fraction_need(o, t, options_);
    Need need;
    need.kind = n.skip ? Need::skip : Need::pack;
    need.target_density = n.target_density;
    need.volume = o.volume;
    return need;
  }

  ChainState apply(int r, int pos, const ChainState& before, const FarmPacking*) override {
    const FractionOutcome& o = at(r, pos).o;
    ChainState after{o.container, before.volume_before + o.volume, before.skip_bound};
    if (o.status == FractionStatus::packed && o.local_density > 0.0) after.skip_bound = std::min(after.skip_bound, o.local_density);
    return after;
  }

  // How long the job runs when not stopped, and what it hands back.
  double duration(const FarmJob& job) const {
    const Recorded& rec = at(job.repetition, job.position);
    if (rec.o.status == FractionStatus::packed || (rec.o.status == FractionStatus::aborted && job.target_density == rec.o.target_density))
      return rec.seconds;
    return full_seconds_;
  }
  FarmPacking packing(const FarmJob& job, double seconds, bool abandoned) const {
    const Recorded& rec = at(job.repetition, job.position);
    FarmPacking p;
    p.job = job;
    p.abandoned = abandoned;
    p.outcome.seconds = seconds;
    p.outcome.status = rec.o.status == FractionStatus::aborted && job.target_density == rec.o.target_density ? FractionStatus::aborted : FractionStatus::packed;
    p.peak_density = rec.o.status == FractionStatus::packed ? 0.0 : 1.0;  // jammed below any target it met, or met them all
    return p;
  }
  const Recorded& at(int r, int pos) const { return record_[static_cast<std::size_t>(r)][static_cast<std::size_t>(pos - 1)]; }
  int count() const { return static_cast<int>(record_.front().size()); }
  int repetitions() const { return repetitions_; }
  ChainState initial() const { return {0.0, 0.0, options_.skip_bound}; }

  // Σ of the recorded packing times: the one-process time.
  double work() const {
    double t = 0;
    for (const auto& rep : record_)
      for (const auto& f : rep) t += f.seconds;
    return t;
  }
  // The longest repetition with unlimited ranks and every guess right: a packed fraction runs
  // from the start; an aborted one once the last fraction before it that changed the state
  // (controlling, or packed below b) is applied; skipped ones take nothing.
  double critical_path() const {
    double longest = 0;
    for (const auto& rep : record_) {
      double applied = 0, known = 0;
      for (const auto& f : rep) {
        const double done = f.o.status == FractionStatus::packed ? f.seconds : known + f.seconds;
        applied = std::max(applied, done);
        if (f.o.status == FractionStatus::packed) known = applied;
      }
      longest = std::max(longest, applied);
    }
    return longest;
  }

 private:
  EstimateOptions options_;
  int repetitions_;
  double full_seconds_ = 0;
  std::vector<std::vector<Recorded>> record_;
};

struct Flight {
  FarmJob job;
  double start = 0, end = 0;
  bool abandoned = false;
};

struct Outcome {
  double wall = 0;
  FarmStats stats;
};

// P ranks; each free rank takes the farm's next job; the earliest to end reports back.
Outcome simulate(RecordedMethod& method, int ranks, bool ahead) {
  TaskFarm farm(method, method.repetitions(), method.count(), method.initial(), ranks, ahead);
  std::map<std::uint64_t, Flight> flying;
  double now = 0;
  while (!farm.done()) {
    while (static_cast<int>(flying.size()) < ranks) {
      const auto job = farm.next_job();
      if (!job) break;
      flying[job->id] = {*job, now, now + method.duration(*job), false};
    }
    for (const auto id : farm.take_stops()) flying.at(id).end = now, flying.at(id).abandoned = true;
    for (const auto& [id, bound] : farm.take_bounds()) {
      Flight& f = flying.at(id);
      const Recorded& rec = method.at(f.job.repetition, f.job.position);
      if (rec.o.status != FractionStatus::aborted) continue;  // jams below its bound: runs to the end
      const double passes = std::max(now, f.start + rec.seconds);
      if (passes < f.end) f.end = passes, f.abandoned = true;
    }
    if (flying.empty()) throw std::logic_error("simulation: the farm waits with no packing in flight");
    auto next = std::min_element(flying.begin(), flying.end(), [](const auto& a, const auto& b) { return a.second.end < b.second.end; });
    const Flight f = next->second;
    flying.erase(next);
    now = f.end;
    farm.finished(method.packing(f.job, f.end - f.start, f.abandoned));
  }
  return {now, farm.stats()};
}

std::vector<int> parse_ranks(const std::string& text) {
  std::vector<int> out;
  std::size_t at = 0;
  while (at < text.size()) {
    const std::size_t comma = text.find(',', at);
    out.push_back(std::stoi(text.substr(at, comma - at)));
    at = comma == std::string::npos ? text.size() : comma + 1;
  }
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    if (argc < 2) throw std::invalid_argument("usage: bench_farm RESULT.json [--repeat R] [--ranks 4,16,64,256] [--no-ahead]");
    const json j = io::read_json_file(argv[1]);
    int repetitions = j.at("repetitions_count").get<int>();
    std::vector<int> ranks{4, 16, 64, 256};
    bool ahead = true;
    for (int k = 2; k < argc; ++k) {
      const std::string a = argv[k];
      if (a == "--repeat" && k + 1 < argc) repetitions = std::stoi(argv[++k]);
      else if (a == "--ranks" && k + 1 < argc) ranks = parse_ranks(argv[++k]);
      else if (a == "--no-ahead") ahead = false;
      else throw std::invalid_argument("unknown option " + a);
    }
    RecordedMethod method(j, repetitions);
    const double work = method.work(), path = method.critical_path();
    std::printf("%s: R = %d, %d fractions, one process %.0f s, critical path %.0f s (run ahead, unlimited ranks)%s\n", argv[1], repetitions,
                method.count(), work, path, ahead ? "" : "; no run-ahead");
    std::printf("%6s %10s %8s %10s %7s %6s %6s %9s\n", "P", "wall (s)", "speedup", "efficiency", "ahead", "used", "redone", "lost (s)");
    for (const int p : ranks) {
      const Outcome o = simulate(method, p, ahead);
      std::printf("%6d %10.0f %8.2f %10.3f %7d %6d %6d %9.0f\n", p, o.wall, work / o.wall, work / (p * o.wall), o.stats.ahead, o.stats.ahead_used,
                  o.stats.redone, o.stats.seconds_lost);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_farm: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
