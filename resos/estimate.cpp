#include "resos/estimate.hpp"

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iomanip>
#include <limits>
#include <map>
#include <mutex>
#include <numeric>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <system_error>
#include <thread>

#include <nlohmann/json.hpp>

namespace resos {
namespace {

using json = nlohmann::json;
using clock_type = std::chrono::steady_clock;
constexpr double nan = std::numeric_limits<double>::quiet_NaN();
constexpr int resume_format = 2;  // 2: the weighted contact law (older records packed with the plain law)

// Thrown through the engine's progress callback to stop a side-by-side packing after another
// repetition failed.
struct Cancelled {};

double seconds_since(clock_type::time_point start) { return std::chrono::duration<double>(clock_type::now() - start).count(); }

// Temporary file in the same folder, renamed into place: an interrupted run never leaves a
// truncated record. (resos_method sits below resos_io in the link order, hence not io::.)
void write_file_atomically(const std::filesystem::path& path, const std::string& text) {
  auto tmp = path;
  tmp += ".tmp" + std::to_string(::getpid());
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw std::runtime_error("cannot open " + tmp.string() + " for writing");
    out << text;
    out.flush();
    if (!out) {
      std::error_code ignored;
      std::filesystem::remove(tmp, ignored);
      throw std::runtime_error("error writing " + tmp.string());
    }
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::filesystem::remove(tmp, ec);
    throw std::runtime_error("cannot write " + path.string() + ": " + ec.message());
  }
}

json read_json_file(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot read " + path.string());
  try {
    return json::parse(in);
  } catch (const json::exception& e) {
    throw std::runtime_error(path.string() + ": not a valid resume record (" + e.what() + "); remove it to redo that packing");
  }
}

// Mean and standard error s/√n (NaN for n < 2).
std::pair<double, double> mean_stderr(const std::vector<double>& x) {
  if (x.empty()) return {nan, nan};
  const double n = static_cast<double>(x.size());
  const double mean = std::accumulate(x.begin(), x.end(), 0.0) / n;
  if (x.size() < 2) return {mean, nan};
  double ss = 0.0;
  for (double v : x) ss += (v - mean) * (v - mean);
  return {mean, std::sqrt(ss / (n - 1.0)) / std::sqrt(n)};
}

json number_or_null(double x) { return std::isfinite(x) ? json(x) : json(nullptr); }

// The resume directory: inputs.json with the canonical inputs, one record per finished packing.
class ResumeStore {
 public:
  ResumeStore(std::filesystem::path dir, const json& inputs) : dir_(std::move(dir)), fingerprint_(fingerprint(inputs)) {
    std::error_code ec;
    std::filesystem::create_directories(dir_, ec);
    if (ec) throw std::runtime_error("--resume: cannot create " + dir_.string() + ": " + ec.message());
    const auto file = dir_ / "inputs.json";
    if (std::filesystem::exists(file)) {
      const json stored = read_json_file(file);
      if (stored != inputs) {
        std::string key = "?";
        for (auto it = inputs.begin(); it != inputs.end(); ++it)
          if (!stored.contains(it.key()) || stored.at(it.key()) != it.value()) {
            key = it.key();
            break;
          }
        throw std::runtime_error("--resume: " + dir_.string() + " holds results of a different mixture or options (they differ in '" + key +
                                 "'); use another directory or remove it");
      }
    } else {
      write_file_atomically(file, inputs.dump(1) + "\n");
    }
  }

  std::optional<json> load(int repetition, int fraction) const {
    const auto path = resume_record_path(dir_, repetition, fraction);
    if (!std::filesystem::exists(path)) return std::nullopt;
    json record = read_json_file(path);
    if (record.value("fingerprint", std::string{}) != fingerprint_)
      throw std::runtime_error("--resume: " + path.string() + " belongs to a different mixture or options; refusing to mix results");
    return record;
  }

  void save(int repetition, int fraction, json record) const {
    record["fingerprint"] = fingerprint_;
    write_file_atomically(resume_record_path(dir_, repetition, fraction), record.dump(1) + "\n");
  }

 private:
  std::filesystem::path dir_;
  std::string fingerprint_;
};

json record_of(const FractionOutcome& o) {
  return {{"repetition", o.repetition},
          {"fraction", o.fraction},
          {"status", to_string(o.status)},
          {"active", o.active},
          {"v_active", o.v_active},
          {"v_boundary", o.v_boundary},
          {"target_density", o.target_density},
          {"container_volume", o.container_volume},
          {"box_length", o.box_length},
          {"packing_density", o.packing_density},
          {"max_relative_overlap", o.max_relative_overlap},
          {"packing_seed", o.packing_seed},
          {"seconds", o.seconds},
          {"steps", o.steps},
          {"annealed", o.annealed},
          {"device", o.device},
          {"warnings", o.warnings}};
}

// Restores a packing's result, after checking it was made from the very same sample and threshold.
void restore(FractionOutcome& o, const json& r, const std::filesystem::path& where) {
  const bool same = r.at("active").get<std::size_t>() == o.active && r.at("v_active").get<double>() == o.v_active &&
                    r.at("v_boundary").get<double>() == o.v_boundary && r.at("target_density").get<double>() == o.target_density;
  if (!same)
    throw std::runtime_error("--resume: " + where.string() +
                             " was computed from another sample or skip threshold; refusing to mix results (remove the directory to start over)");
  const std::string status = r.at("status").get<std::string>();
  if (status != "packed" && status != "aborted") throw std::runtime_error("--resume: " + where.string() + ": unknown status '" + status + "'");
  o.status = status == "packed" ? FractionStatus::packed : FractionStatus::aborted;
  o.container_volume = r.at("container_volume").get<double>();
  o.box_length = r.at("box_length").get<double>();
  o.packing_density = r.at("packing_density").get<double>();
  o.max_relative_overlap = r.at("max_relative_overlap").get<double>();
  o.seconds = r.at("seconds").get<double>();
  o.steps = r.at("steps").get<long>();
  o.annealed = r.value("annealed", false);
  o.device = r.at("device").get<std::string>();
  o.warnings = r.at("warnings").get<std::vector<std::string>>();
  o.resumed = true;
}

// The engine protocol's settings: what makes two packings of one sample the same (the resume
// fingerprint's "packing" block, and the report's with threads and device added).
json protocol_json(const kernels::PackingOptions& k) {
  return {{"max_relative_overlap", k.max_relative_overlap},
          {"density_tolerance", k.density_tolerance},
          {"initial_density", k.initial_density},
          {"compression_step", k.compression_step},
          {"compression_overlap", k.compression_overlap},
          {"quench_steps", k.quench_steps},
          {"refine_step", k.refine_step},
          {"refine_budget", k.refine_budget},
          {"jam_ratio", k.jam_ratio},
          {"max_steps", k.max_steps},
          {"contact_law", kernels::contact_law_name(k.contact_law)},
          {"anneal", kernels::anneal_name(k.anneal)},
          {"anneal_polydispersity", k.anneal_polydispersity},
          {"anneal_overlap", k.anneal_overlap},
          {"anneal_decay", k.anneal_decay},
          {"anneal_floor", k.anneal_floor}};
}

json setup_fraction_json(const FractionSetup& f) {
  return {{"index", f.index},
          {"lower", f.lower},
          {"upper", f.upper},
          {"p", f.p},
          {"empty", f.empty},
          {"merged", f.merged},
          {"last", f.last},
          {"boundary_ratio", number_or_null(f.boundary_ratio)},
          {"window_upper", f.window_upper},
          {"cdf_lower", f.cdf_lower},
          {"cdf_upper", f.cdf_upper},
          {"active_share", f.active_share},
          {"expected_active", f.expected_active},
          {"expected_boundary", f.expected_boundary},
          {"d_min", f.d_min},
          {"d_max", f.d_max},
          {"d_min_active", f.d_min_active},
          {"d_max_active", f.d_max_active},
          {"size_ratio", f.size_ratio},
          {"expected_box_length", f.expected_box_length},
          {"expected_dmax_over_l", f.expected_dmax_over_l},
          {"over_limit", f.over_limit}};
}

}  // namespace

const char* to_string(FractionStatus status) {
  switch (status) {
    case FractionStatus::packed: return "packed";
    case FractionStatus::aborted: return "aborted";
    case FractionStatus::skipped: return "skipped";
  }
  return "?";
}

Packer default_packer() {
  return [](std::span<const double> diameters, const kernels::PackingOptions& options) { return kernels::pack(diameters, options); };
}

std::filesystem::path resume_record_path(const std::filesystem::path& dir, int repetition, int fraction) {
  char name[64];
  std::snprintf(name, sizeof name, "rep%04d_fraction%04d.json", repetition, fraction);
  return dir / name;
}

int resume_record_count(const std::filesystem::path& dir) {
  int count = 0, repetition = 0, fraction = 0;
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator(dir, ec)) {
    // Exactly a record's name: not inputs.json, the lock, or a record's temporary file.
    const std::string name = entry.path().filename().string();
    count += std::sscanf(name.c_str(), "rep%d_fraction%d", &repetition, &fraction) == 2 &&
             name == resume_record_path({}, repetition, fraction).string();
  }
  return count;
}

json resume_inputs(const NumberDistribution& psd, const Setup& setup, const EstimateOptions& o) {
  json fractions = json::array();
  for (const auto& f : setup.fraction) fractions.push_back({f.lower, f.upper, f.empty ? 0.0 : f.window_upper});
  return {{"format", resume_format},
          {"diameter", psd.diameter},
          {"probability", psd.probability},
          {"n", setup.n},
          {"no_boundary", setup.no_boundary},
          {"fractions", fractions},
          {"seed", o.seed},
          {"skip", o.skip},
          {"skip_bound", o.skip ? o.skip_bound : 0.0},
          {"packing", protocol_json(o.packing)}};
}

std::string fingerprint(const json& inputs) {
  std::uint64_t h = 0xcbf29ce484222325ull;  // FNV-1a 64
  for (unsigned char ch : inputs.dump()) h = (h ^ ch) * 0x100000001b3ull;
  char hex[17];
  std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(h));
  return hex;
}

EstimateResult estimate(const NumberDistribution& psd, const Setup& setup, const EstimateOptions& options, const EstimateHooks& hooks) {
  if (options.repetitions < 1) throw std::invalid_argument("--repeat: R must be at least 1");
  if (options.skip && !(options.skip_bound > 0.0 && options.skip_bound <= 1.0))
    throw std::invalid_argument("--skip-bound: b must lie in (0, 1]");
  const auto fractions = setup.nonempty();
  if (fractions.empty()) throw std::invalid_argument("estimate: the setup has no non-empty fraction");
  const auto start = clock_type::now();
  const Packer packer = hooks.packer ? hooks.packer : default_packer();
  if (options.jobs < 1) throw std::invalid_argument("--jobs: at least 1");
  const int jobs = std::min(options.jobs, options.repetitions);
  if (jobs > 1 && options.packing.threads < 1)
    throw std::invalid_argument("estimate: repetitions side by side need the threads per packing set (packing.threads > 0)");
  std::mutex hook_mutex;  // events, snapshots and progress of side-by-side repetitions, one at a time
  std::atomic<bool> cancelled{false};
  auto stop_if_asked = [&] {
    if (options.stop && options.stop->load()) throw EstimateInterrupted("interrupted");
  };
  auto emit = [&](const EstimateEvent& e) {
    if (!hooks.on_event) return;
    const std::lock_guard lock(hook_mutex);
    hooks.on_event(e);
  };
  auto event = [](EstimateEventKind kind, int r, int position, int count, const FractionSetup* f) {
    EstimateEvent e{};
    e.kind = kind;
    e.repetition = r, e.position = position, e.count = count, e.fraction = f;
    return e;
  };

  EstimateResult result;
  result.setup = setup;
  result.options = options;
  result.options.jobs = jobs;  // as run: never more than the repetitions
  result.options.packing.progress = nullptr;
  const json inputs = resume_inputs(psd, setup, options);
  result.fingerprint = fingerprint(inputs);
  std::optional<ResumeStore> store;
  if (!options.resume_dir.empty()) store.emplace(options.resume_dir, inputs);
  const int count = static_cast<int>(fractions.size());

  // One repetition: its fractions in increasing size, each threshold from the ones before (§6–§7).
  auto run_repetition = [&](int r) {
    const auto rep_start = clock_type::now();
    RepetitionOutcome rep;
    rep.repetition = r;
    double c = 0.0;     // C_{1..i−1}
    double vsum = 0.0;  // V_1 + … + V_{i−1}
    // The skip bound b in use: lowered to the smallest local density packed so far in this
    // repetition, so that skipping stays exact for mixtures whose fractions pack far looser
    // than b (fines among a coarse window: local densities of 0.02–0.04 in the wide mixture).
    double bound = options.skip_bound;
    for (int pos = 0; pos < count; ++pos) {
      stop_if_asked();
      const FractionSetup& f = *fractions[static_cast<std::size_t>(pos)];
      FractionOutcome o;
      o.repetition = r;
      o.fraction = f.index;
      o.offset = sampling_offset(options.seed, r, f.index);
      o.packing_seed = packing_seed(options.seed, r, f.index);
      const FractionSample sample = make_fraction_sample(psd, f, setup.n, o.offset);
      o.active = sample.active_count;
      o.boundary = sample.boundary_count();
      o.p = f.p;
      o.v_active = sample.v_active;
      o.v_boundary = sample.v_boundary;
      o.sample_d_min = sample.diameter.front();
      o.sample_d_max = sample.diameter.back();
      o.weight = fraction_weight(f.p, o.active);  // w_i = p_i/L_i
      o.volume = o.weight * o.v_active;           // V_i = w_i·V_act
      o.threshold = c + o.volume;                 // A_i = C_{1..i−1} + V_i
      const bool first = pos == 0;                // C_{1..1} = C_1⁺: nothing to skip or abort on

      EstimateEvent started = event(EstimateEventKind::fraction_started, r, pos + 1, count, &f);
      RecursionStep step;
      if (options.skip && !first && should_skip(o.threshold, o.volume, bound)) {
        o.status = FractionStatus::skipped;
        o.container_volume = o.container_plus = o.local_density = o.packing_density = o.box_length = o.dmax_over_l = nan;
        o.max_relative_overlap = nan;
        started.note = "skip";
        emit(started);
        step = floating_step(c, o.volume);
      } else {
        if (options.skip && !first) {
          const double target = abort_density(o.v_active, o.v_boundary, o.threshold, o.weight);
          if (target < 1.0) o.target_density = target;  // ≥ 1 can never be reached: no abort
        }
        std::optional<json> record;
        if (store) record = store->load(r, f.index);
        if (record) {
          restore(o, *record, resume_record_path(options.resume_dir, r, f.index));
          started.note = "resume";
          emit(started);
        } else {
          started.note = o.target_density > 0 ? "pack, abort at phi >= " + std::to_string(o.target_density) : "pack";
          emit(started);
          kernels::PackingOptions k = options.packing;
          k.seed = o.packing_seed;
          k.target_density = o.target_density;
          if (hooks.on_event || jobs > 1 || options.stop)
            k.progress = [&](const kernels::PackingProgress& p) {
              if (cancelled) throw Cancelled{};  // another repetition failed
              stop_if_asked();
              if (!hooks.on_event) return;
              EstimateEvent e = event(EstimateEventKind::packing_progress, r, pos + 1, count, &f);
              e.progress = &p;
              emit(e);
            };
          const auto t0 = clock_type::now();
          const kernels::Packing packing = packer(sample.diameter, k);
          o.seconds = seconds_since(t0);
          o.status = packing.reached_target && o.target_density > 0 ? FractionStatus::aborted : FractionStatus::packed;
          o.box_length = packing.box_length;
          o.container_volume = packing.box_length * packing.box_length * packing.box_length;  // C(z) = L³
          o.packing_density = packing.packing_density;
          o.max_relative_overlap = packing.max_relative_overlap;
          o.steps = packing.steps;
          o.annealed = packing.annealed;
          o.device = packing.device;
          o.warnings = packing.warnings;
          if (store) store->save(r, f.index, record_of(o));
          if (hooks.on_packing) {
            const std::lock_guard lock(hook_mutex);  // snapshot writers (HDF5) are not thread-safe
            hooks.on_packing(FractionPacking{f, sample, packing, o});
          }
        }
        const FractionTerms terms = fraction_terms(o.p, o.active, o.v_active, o.v_boundary, o.container_volume);
        o.container_plus = terms.container;
        o.local_density = terms.local_density;
        o.dmax_over_l = o.sample_d_max / o.box_length;
        // Aborted at a valid state with C_i⁺ ≤ A_i: C_{1..i} = A_i exactly (§7).
        step = o.status == FractionStatus::aborted ? floating_step(c, o.volume) : recursion_step(c, o.volume, terms.container);
        if (o.status == FractionStatus::packed && o.local_density > 0.0) bound = std::min(bound, o.local_density);
      }
      o.branch = step.branch;
      o.container = step.container;
      c = step.container;
      vsum += o.volume;
      o.partial_estimate = packing_estimate(vsum, c);
      rep.fractions.push_back(std::move(o));
      EstimateEvent finished = event(EstimateEventKind::fraction_finished, r, pos + 1, count, &f);
      finished.outcome = &rep.fractions.back();
      emit(finished);
    }
    rep.estimate = packing_estimate(vsum, c);  // Φ̂ = ΣV_i / C_{1..m}
    rep.seconds = seconds_since(rep_start);
    auto& kept = result.repetitions[static_cast<std::size_t>(r)];
    kept = std::move(rep);
    EstimateEvent done = event(EstimateEventKind::repetition_finished, r, count, count, nullptr);
    done.repetition_outcome = &kept;
    emit(done);
  };
  result.repetitions.resize(static_cast<std::size_t>(options.repetitions));
  if (jobs == 1) {
    for (int r = 0; r < options.repetitions; ++r) run_repetition(r);
  } else {
    // Side by side (§8): each worker takes the next repetition not yet begun. The first error
    // stops the others at their next progress report; it is rethrown once all have stopped.
    std::atomic<int> next{0};
    std::exception_ptr error;
    std::vector<std::thread> workers;
    for (int w = 0; w < jobs; ++w)
      workers.emplace_back([&] {
        for (int r = next++; r < options.repetitions && !cancelled; r = next++) {
          try {
            run_repetition(r);
          } catch (const Cancelled&) {
            return;
          } catch (...) {
            const std::lock_guard lock(hook_mutex);
            if (!error) error = std::current_exception();
            cancelled = true;
            return;
          }
        }
      });
    for (auto& w : workers) w.join();
    if (error) std::rethrow_exception(error);
  }

  // Statistics over repetitions (§8), per fraction too.
  std::vector<double> estimates;
  double full_seconds = 0.0;
  int full_count = 0;
  for (const auto& rep : result.repetitions) {
    estimates.push_back(rep.estimate);
    for (const auto& o : rep.fractions) {
      result.packed += o.status == FractionStatus::packed;
      result.aborted += o.status == FractionStatus::aborted;
      result.skipped += o.status == FractionStatus::skipped;
      result.resumed += o.resumed;
      if (o.status != FractionStatus::skipped && !o.resumed) result.packing_seconds += o.seconds;
      if (o.status == FractionStatus::packed) full_seconds += o.seconds, ++full_count;
    }
  }
  std::tie(result.mean, result.standard_error) = mean_stderr(estimates);
  if (full_count > 0) {
    const double mean_full = full_seconds / full_count;
    for (const auto& rep : result.repetitions)
      for (const auto& o : rep.fractions) {
        if (o.status == FractionStatus::skipped) result.seconds_saved += mean_full;
        if (o.status == FractionStatus::aborted) result.seconds_saved += std::max(0.0, mean_full - o.seconds);
      }
  }
  for (int pos = 0; pos < count; ++pos) {
    FractionSummary s;
    s.fraction = fractions[static_cast<std::size_t>(pos)]->index;
    std::vector<double> local, partial;
    for (const auto& rep : result.repetitions) {
      const auto& o = rep.fractions[static_cast<std::size_t>(pos)];
      s.packed += o.status == FractionStatus::packed;
      s.aborted += o.status == FractionStatus::aborted;
      s.skipped += o.status == FractionStatus::skipped;
      s.controlling += o.branch == Branch::controlling;
      if (o.status == FractionStatus::packed) local.push_back(o.local_density);
      partial.push_back(o.partial_estimate);
      if (o.status != FractionStatus::skipped) s.seconds += o.seconds;
    }
    std::tie(s.local_density_mean, s.local_density_stderr) = mean_stderr(local);
    std::tie(s.partial_estimate_mean, s.partial_estimate_stderr) = mean_stderr(partial);
    result.fractions.push_back(s);
  }
  // The skip rule is exact only while local densities stay above b (§7): say so when a packed
  // fraction falls below it.
  if (options.skip) {
    double lowest = 1.0;
    int below = 0;
    for (const auto& rep : result.repetitions)
      for (const auto& o : rep.fractions)
        if (o.status == FractionStatus::packed && o.local_density < options.skip_bound) ++below, lowest = std::min(lowest, o.local_density);
    if (below > 0)
      result.notes.push_back(std::to_string(below) + " packed fraction(s) have local density below the skip bound b = " +
                             std::to_string(options.skip_bound) + " (lowest " + std::to_string(lowest) +
                             "): b was lowered to the lowest local density packed so far for the later skip decisions;"
                             " skipping is exact only if no skipped fraction packs looser still — check with --no-skip");
  }
  // Φ̂ rests on the last controlling fraction j (C_{1..m} = C_j⁺ + V_{j+1} + … + V_m). When its
  // window leaves coarser classes out of its sample, so are their walls, which loosen the
  // fines: the window is the method's main approximation (§5), and a wider one lowers Φ̂.
  if (!setup.no_boundary) {
    std::map<int, int> resting;  // fraction index → repetitions whose estimate rests on it
    for (const auto& rep : result.repetitions) {
      const FractionOutcome* last = nullptr;
      for (const auto& o : rep.fractions)
        if (o.branch == Branch::controlling) last = &o;
      if (last) ++resting[last->fraction];
    }
    for (const auto& [index, reps] : resting) {
      const FractionSetup& f = setup.fraction[static_cast<std::size_t>(index - 1)];
      if (f.last || !(f.d_max < setup.largest)) continue;
      std::ostringstream note;
      note << std::setprecision(4) << "the estimate rests on fraction " << index << " (controlling in " << reps << " of " << result.repetitions.size()
           << " repetitions), whose boundary window ends at " << f.d_max << " (rho = " << f.boundary_ratio << "): the coarser classes up to "
           << setup.largest << " are not in its sample, nor are their walls, which loosen the fines; a wider window (larger --n, or "
           << "--dmax-over-l) lowers such estimates (Fuller3 by 0.9 points when its coarsest beads enter, the wide example by about 1.2 "
           << "points per doubling of rho: bench/README.md)";
      result.notes.push_back(note.str());
    }
  }
  result.seconds = seconds_since(start);
  return result;
}

json to_json(const Setup& s) {
  json fractions = json::array();
  for (const auto& f : s.fraction) fractions.push_back(setup_fraction_json(f));
  return {{"mode", s.mode},
          {"n", s.n},
          {"fractions", s.fractions},
          {"fractions_effective", s.effective},
          {"active_share", s.active_share},
          {"beta", s.beta},
          {"beta_effective", s.beta_effective},
          {"largest_diameter", s.largest},
          {"largest_probability", s.largest_probability},
          {"dmax_over_l_limit", s.dmax_over_l_limit},
          {"density_guess", s.density_guess},
          {"boundary_ratio", s.boundary_ratio ? number_or_null(*s.boundary_ratio) : json(nullptr)},
          {"no_boundary", s.no_boundary},
          {"notes", s.notes},
          {"fraction", fractions}};
}

json to_json(const EstimateResult& r) {
  std::map<int, const FractionSetup*> setup_of;
  for (const auto& f : r.setup.fraction) setup_of[f.index] = &f;
  json fractions = json::array(), repetitions = json::array(), per_rep = json::array(), summary = json::array();
  for (const auto& rep : r.repetitions) {
    per_rep.push_back(rep.estimate);
    repetitions.push_back({{"repetition", rep.repetition}, {"estimate", rep.estimate}, {"seconds", rep.seconds}});
    for (const auto& o : rep.fractions) {
      const FractionSetup& f = *setup_of.at(o.fraction);
      fractions.push_back({{"repetition", o.repetition},
                           {"fraction", o.fraction},
                           {"lower", f.lower},
                           {"upper", f.upper},
                           {"d_min", f.d_min_active},
                           {"d_max", f.d_max_active},
                           {"p", o.p},
                           {"active", o.active},
                           {"boundary", o.boundary},
                           {"weight", o.weight},
                           {"v_active", o.v_active},
                           {"v_boundary", o.v_boundary},
                           {"volume", o.volume},
                           {"threshold", o.threshold},
                           {"target_density", o.target_density},
                           {"container_volume", number_or_null(o.container_volume)},
                           {"container_plus", number_or_null(o.container_plus)},
                           {"container", o.container},
                           {"local_density", number_or_null(o.local_density)},
                           {"partial_estimate", o.partial_estimate},
                           {"branch", to_string(o.branch)},
                           {"status", to_string(o.status)},
                           {"seconds", o.seconds},
                           {"resumed", o.resumed},
                           {"packing_density", number_or_null(o.packing_density)},
                           {"box_length", number_or_null(o.box_length)},
                           {"dmax_over_l", number_or_null(o.dmax_over_l)},
                           {"expected_dmax_over_l", f.expected_dmax_over_l},
                           {"boundary_ratio", number_or_null(f.boundary_ratio)},
                           {"window_upper", f.window_upper},
                           {"sample_d_min", o.sample_d_min},
                           {"sample_d_max", o.sample_d_max},
                           {"max_relative_overlap", number_or_null(o.max_relative_overlap)},
                           {"offset", o.offset},
                           {"packing_seed", o.packing_seed},
                           {"steps", o.steps},
                           {"annealed", o.annealed},
                           {"device", o.device},
                           {"warnings", o.warnings}});
    }
  }
  for (const auto& s : r.fractions)
    summary.push_back({{"fraction", s.fraction},
                       {"packed", s.packed},
                       {"aborted", s.aborted},
                       {"skipped", s.skipped},
                       {"controlling", s.controlling},
                       {"local_density_mean", number_or_null(s.local_density_mean)},
                       {"local_density_stderr", number_or_null(s.local_density_stderr)},
                       {"partial_estimate_mean", number_or_null(s.partial_estimate_mean)},
                       {"partial_estimate_stderr", number_or_null(s.partial_estimate_stderr)},
                       {"seconds", s.seconds}});
  const auto& k = r.options.packing;
  json packing = protocol_json(k);
  packing["threads"] = k.threads;
  packing["device"] = k.device == kernels::Device::cpu ? "cpu" : k.device == kernels::Device::gpu ? "gpu" : "auto";
  return {{"estimate", {{"mean", r.mean}, {"stderr", number_or_null(r.standard_error)}, {"repetitions", per_rep}}},
          {"fractions_effective", r.setup.effective},
          {"fractions_total", r.setup.fractions},
          {"seconds", r.seconds},
          {"seconds_packing", r.packing_seconds},
          {"seconds_saved", r.seconds_saved},
          {"counts", {{"packed", r.packed}, {"aborted", r.aborted}, {"skipped", r.skipped}, {"resumed", r.resumed}}},
          {"n", r.setup.n},
          {"seed", r.options.seed},
          {"repetitions_count", r.options.repetitions},
          {"jobs", r.options.jobs},
          {"skip", r.options.skip},
          {"skip_bound", r.options.skip_bound},
          {"no_boundary", r.setup.no_boundary},
          {"packing", packing},
          {"fingerprint", r.fingerprint},
          {"notes", r.notes},
          {"resume_dir", r.options.resume_dir.string()},
          {"setup", to_json(r.setup)},
          {"repetitions", repetitions},
          {"fraction_summary", summary},
          {"fractions", fractions}};
}

}  // namespace resos
