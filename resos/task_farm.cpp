#include "resos/task_farm.hpp"

#include <algorithm>
#include <chrono>
#include <stdexcept>

namespace resos {
namespace {

// The state after a fraction that floats: C_{1..i} = A_i, b unchanged (docs/method.md §5).
ChainState floated(const ChainState& s, double volume) {
  return {s.container_before + volume, s.volume_before + volume, s.skip_bound};
}

// Thrown through the engine's progress callback to abandon a farm packing.
struct Abandoned {};

}  // namespace

bool usable_for(const FarmPacking& p, double target) {
  if (p.abandoned || !p.error.empty()) return false;
  if (p.job.target_density == target) return true;  // the very call of the one-process run
  // Neither target was ever met: both runs took the same path (kernels::Packing::peak_density).
  const auto missed = [&](double t) { return t == 0.0 || p.peak_density < t; };
  return missed(p.job.target_density) && missed(target);
}

TaskFarm::TaskFarm(FarmMethod& method, int repetitions, int count, ChainState initial, int ranks, bool run_ahead)
    : method_(method), chains_(static_cast<std::size_t>(repetitions)), count_(count), ranks_(ranks), run_ahead_(run_ahead) {
  for (auto& c : chains_) c.state = initial, c.slots.resize(static_cast<std::size_t>(count));
  for (int r = 0; r < repetitions; ++r) advance(r);
}

bool TaskFarm::done() const {
  return std::all_of(chains_.begin(), chains_.end(), [&](const Chain& c) { return c.frontier == count_; });
}

FarmJob TaskFarm::make_job(int r, int pos, double target, bool ahead) {
  FarmJob job{next_id_++, r, pos + 1, target, ahead};
  ++stats_.jobs, ++busy_;
  stats_.ahead += ahead;
  chains_[static_cast<std::size_t>(r)].slots[static_cast<std::size_t>(pos)].running = job;
  return job;
}

void TaskFarm::stop_running(Slot& slot) {
  stops_.push_back(slot.running->id);
  stopped_.insert(slot.running->id);
  slot.running.reset();
  slot.bound_sent = false;
}

void TaskFarm::discard(Slot& slot) {
  ++stats_.redone;
  stats_.seconds_lost += slot.result->outcome.seconds;
  slot.result.reset();
}

// Applies the frontier if its packing is at hand (or none is needed); false: it waits.
bool TaskFarm::apply_frontier(int r) {
  Chain& c = chains_[static_cast<std::size_t>(r)];
  const int pos = c.frontier;
  Slot& s = c.slots[static_cast<std::size_t>(pos)];
  if (!c.need) c.need = method_.need(r, pos + 1, c.state, true);
  const Need need = *c.need;
  const FarmPacking* used = nullptr;
  if (need.kind == Need::pack) {
    if (s.result && usable_for(*s.result, need.target_density)) {
      used = &*s.result;
    } else {
      if (s.result) discard(s);
      if (s.running) {  // wait for it; tell an ahead one its bound so that it can give up early
        if (s.running->target_density != need.target_density && !s.bound_sent) bounds_.push_back({s.running->id, need.target_density});
        s.bound_sent = true;
        return false;
      }
      s.bounded_ready = true;
      return false;
    }
  } else {
    if (s.running) stop_running(s);
    if (s.result) discard(s);
  }
  const ChainState after = method_.apply(r, pos + 1, c.state, used);
  if (used && used->job.ahead) ++stats_.ahead_used, stats_.seconds_ahead_used += used->outcome.seconds;
  if (need.kind != Need::skip && !(after == floated(c.state, need.volume))) controlled_.insert(pos);
  c.state = after;
  c.need.reset();
  s = Slot{};
  ++c.frontier;
  return true;
}

void TaskFarm::advance(int r) {
  Chain& c = chains_[static_cast<std::size_t>(r)];
  while (c.frontier < count_ && apply_frontier(r)) {}
  review_ahead(r);
}

// The guessed state before position pos: every fraction from the frontier to pos − 1 skipped
// or floating. None when a fraction in between probably controls.
std::optional<ChainState> TaskFarm::guess(int r, int pos) {
  const Chain& c = chains_[static_cast<std::size_t>(r)];
  ChainState s = c.state;
  for (int j = c.frontier; j < pos; ++j) {
    const Need n = method_.need(r, j + 1, s, false);
    if (n.kind != Need::skip && !floats_probably(j)) return std::nullopt;
    s = floated(s, n.volume);
  }
  return s;
}

// Ahead jobs whose fraction probably floats and whose target is not that of the present guess
// are stopped (or their results dropped): a floating fraction's packing is usable only with
// its exact target.
void TaskFarm::review_ahead(int r) {
  Chain& c = chains_[static_cast<std::size_t>(r)];
  for (int pos = c.frontier + 1; pos < count_; ++pos) {
    Slot& s = c.slots[static_cast<std::size_t>(pos)];
    const FarmJob* job = s.running ? &*s.running : s.result ? &s.result->job : nullptr;
    if (!job || !floats_probably(pos)) continue;
    const std::optional<ChainState> g = guess(r, pos);
    if (!g) continue;
    const Need n = method_.need(r, pos + 1, *g, false);
    if (n.kind == Need::pack && n.target_density == job->target_density) continue;
    if (n.kind == Need::skip) s.guessed_skip = g;
    if (s.running) stop_running(s);
    if (s.result) discard(s);
  }
}

std::optional<FarmJob> TaskFarm::bounded_job() {
  std::optional<std::pair<int, int>> best;  // (position, repetition): the lowest position first
  for (int r = 0; r < static_cast<int>(chains_.size()); ++r) {
    const Chain& c = chains_[static_cast<std::size_t>(r)];
    if (c.frontier < count_ && c.slots[static_cast<std::size_t>(c.frontier)].bounded_ready && (!best || c.frontier < best->first))
      best = std::pair{c.frontier, r};
  }
  if (!best) return std::nullopt;
  Chain& c = chains_[static_cast<std::size_t>(best->second)];
  c.slots[static_cast<std::size_t>(best->first)].bounded_ready = false;
  return make_job(best->second, best->first, c.need->target_density, false);
}

// The packing nearest its repetition's frontier that has no job, with the target of the guess.
std::optional<FarmJob> TaskFarm::ahead_job() {
  for (;;) {
    std::optional<std::pair<int, int>> best;  // (depth, repetition)
    int best_pos = 0;
    std::optional<ChainState> best_guess;
    for (int r = 0; r < static_cast<int>(chains_.size()); ++r) {
      const Chain& c = chains_[static_cast<std::size_t>(r)];
      for (int pos = c.frontier + 1; pos < count_ && (!best || pos - c.frontier < best->first); ++pos) {
        const Slot& s = c.slots[static_cast<std::size_t>(pos)];
        if (s.running || s.result || s.kept) continue;
        std::optional<ChainState> g = guess(r, pos);
        if (s.guessed_skip && g && *g == *s.guessed_skip) continue;
        best = std::pair{pos - c.frontier, r}, best_pos = pos, best_guess = g;
        break;
      }
    }
    if (!best) return std::nullopt;
    const int r = best->second;
    Chain& c = chains_[static_cast<std::size_t>(r)];
    Slot& s = c.slots[static_cast<std::size_t>(best_pos)];
    const Need n = method_.need(r, best_pos + 1, best_guess ? *best_guess : c.state, false);
    if (n.kind == Need::kept) {
      s.kept = true;
      continue;
    }
    if (best_guess && n.kind == Need::skip) {
      s.guessed_skip = best_guess;
      continue;
    }
    return make_job(r, best_pos, best_guess && n.kind == Need::pack ? n.target_density : 0.0, true);
  }
}

std::optional<FarmJob> TaskFarm::next_job() {
  if (auto job = bounded_job()) return job;
  if (run_ahead_) return ahead_job();
  return std::nullopt;
}

// Bounded packings waiting while every rank is busy: stop the ahead jobs farthest from their
// frontier to make room.
void TaskFarm::make_room() {
  int waiting = 0;
  for (const auto& c : chains_) waiting += c.frontier < count_ && c.slots[static_cast<std::size_t>(c.frontier)].bounded_ready;
  int room = ranks_ - busy_ + static_cast<int>(stopped_.size());
  while (waiting > room) {
    Slot* deepest = nullptr;
    int depth = 0;
    for (auto& c : chains_)
      for (int pos = c.frontier + 1; pos < count_; ++pos) {
        Slot& s = c.slots[static_cast<std::size_t>(pos)];
        if (s.running && s.running->ahead && pos - c.frontier > depth) deepest = &s, depth = pos - c.frontier;
      }
    if (!deepest) return;
    stop_running(*deepest);
    ++room;
  }
}

void TaskFarm::finished(const FarmPacking& p) {
  --busy_;
  if (stopped_.erase(p.job.id)) {
    ++stats_.redone;
    stats_.seconds_lost += p.outcome.seconds;
    make_room();
    return;
  }
  Slot& s = chains_[static_cast<std::size_t>(p.job.repetition)].slots[static_cast<std::size_t>(p.job.position - 1)];
  if (!s.running || s.running->id != p.job.id) throw std::logic_error("task farm: a packing came back that was not handed out");
  s.running.reset();
  s.bound_sent = false;
  if (!p.error.empty()) throw std::runtime_error(p.error);
  if (p.abandoned)
    ++stats_.redone, stats_.seconds_lost += p.outcome.seconds;
  else
    s.result = p;
  advance(p.job.repetition);
  make_room();
}

// ---- The estimate's method ------------------------------------------------------------------

EstimateFarm::EstimateFarm(const NumberDistribution& psd, const Setup& setup, const EstimateOptions& options, const EstimateHooks& hooks)
    : psd_(psd), setup_(setup), options_(options), fractions_(setup.nonempty()), runner_(psd, options_, hooks),
      terms_(static_cast<std::size_t>(options.repetitions), std::vector<std::optional<FractionOutcome>>(fractions_.size())),
      kept_(static_cast<std::size_t>(options.repetitions), std::vector<signed char>(fractions_.size(), -1)),
      repetitions_(static_cast<std::size_t>(options.repetitions)) {
  for (int r = 0; r < options.repetitions; ++r) repetitions_[static_cast<std::size_t>(r)].repetition = r;
}

FractionTask EstimateFarm::task(int repetition, int position, const ChainState& before) const {
  FractionTask t;
  t.fraction = *fractions_[static_cast<std::size_t>(position - 1)];
  t.seed = options_.seed, t.repetition = repetition;
  t.position = position, t.count = count();
  t.container_before = before.container_before, t.volume_before = before.volume_before, t.skip_bound = before.skip_bound;
  return t;
}

const FractionOutcome& EstimateFarm::terms(int repetition, int position) {
  auto& kept = terms_[static_cast<std::size_t>(repetition)][static_cast<std::size_t>(position - 1)];
  if (!kept) kept = runner_.sample_terms(task(repetition, position, {}));
  return *kept;
}

bool EstimateFarm::kept(int repetition, int position) {
  if (!runner_.store()) return false;
  auto& known = kept_[static_cast<std::size_t>(repetition)][static_cast<std::size_t>(position - 1)];
  if (known < 0) known = runner_.store()->load(repetition, fractions_[static_cast<std::size_t>(position - 1)]->index).has_value();
  return known > 0;
}

FarmMethod::Need EstimateFarm::need(int repetition, int position, const ChainState& before, bool real) {
  (void)real;  // the store is asked either way: a kept packing is never run ahead
  const FractionOutcome& o = terms(repetition, position);
  const FractionNeed n = fraction_need(o, task(repetition, position, before), options_);
  Need need;
  need.volume = o.volume;
  need.target_density = n.target_density;
  if (n.skip)
    need.kind = Need::skip;
  else if (kept(repetition, position))
    need.kind = Need::kept;
  return need;
}

ChainState EstimateFarm::apply(int repetition, int position, const ChainState& before, const FarmPacking* packing) {
  runner_.stop_if_asked();
  const FractionTask t = task(repetition, position, before);
  FractionOutcome o = runner_.run_fraction(t, terms(repetition, position), [&](FractionOutcome& fresh) {
    if (!packing) throw std::logic_error("task farm: fraction " + std::to_string(fresh.fraction) + " applied without its packing");
    copy_packing_results(fresh, packing->outcome);
  });
  ChainState after{o.container, before.volume_before + o.volume, before.skip_bound};
  if (o.status == FractionStatus::packed && o.local_density > 0.0) after.skip_bound = std::min(after.skip_bound, o.local_density);
  RepetitionOutcome& rep = repetitions_[static_cast<std::size_t>(repetition)];
  rep.fractions.push_back(std::move(o));
  if (position == count()) {
    rep.estimate = packing_estimate(after.volume_before, after.container_before);  // Φ̂ = ΣV_i / C_{1..m}
    EstimateEvent done{};
    done.kind = EstimateEventKind::repetition_finished;
    done.repetition = repetition, done.position = done.count = count();
    done.repetition_outcome = &rep;
    runner_.emit(done);
  }
  return after;
}

EstimateResult EstimateFarm::result(const FarmStats& stats, int ranks, double seconds) {
  EstimateResult result;
  result.distribution = psd_;
  result.setup = setup_;
  result.options = options_;
  result.options.packing.progress = nullptr;
  if (runner_.store()) result.resume_dir = runner_.store()->location();
  result.repetitions = repetitions_;
  summarise(result);
  result.notes = estimate_notes(result);
  result.seconds = seconds;
  result.farm = stats;
  result.farm->ranks = ranks;
  return result;
}

// ---- A rank's work --------------------------------------------------------------------------

FarmPacking pack_farm_job(const NumberDistribution& psd, const Setup& setup, const EstimateOptions& options, const FarmJob& job,
                          const Packer& packer, const std::function<bool(double)>& keep_going) {
  const FractionSetup& f = *setup.nonempty()[static_cast<std::size_t>(job.position - 1)];
  const FractionSample sample = make_fraction_sample(psd, f, f.n, sampling_offset(options.seed, job.repetition, f.index));
  kernels::PackingOptions k = options.packing;
  k.seed = packing_seed(options.seed, job.repetition, f.index);
  k.target_density = job.target_density;
  k.progress = [&](const kernels::PackingProgress& p) {
    if (!keep_going(p.packing_density)) throw Abandoned{};
  };
  FarmPacking out;
  out.job = job;
  out.outcome.repetition = job.repetition, out.outcome.fraction = f.index;
  const auto start = std::chrono::steady_clock::now();
  const auto elapsed = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(); };
  try {
    const kernels::Packing packing = packer(sample.diameter, k);
    FractionOutcome& o = out.outcome;
    o.seconds = elapsed();
    record_packing(o, packing, job.target_density);
    out.peak_density = packing.peak_density;
  } catch (const Abandoned&) {
    out.abandoned = true, out.outcome.seconds = elapsed();
  } catch (const std::exception& e) {
    out.abandoned = true, out.outcome.seconds = elapsed();
    if (!job.ahead) out.error = e.what();  // the one-process run fails there too
  }
  return out;
}

}  // namespace resos
