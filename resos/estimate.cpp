#include "resos/estimate.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <exception>
#include <iomanip>
#include <limits>
#include <map>
#include <mutex>
#include <numeric>
#include <sstream>
#include <stdexcept>
#include <thread>

#include "resos/systematic_error.hpp"

namespace resos {
namespace {

using clock_type = std::chrono::steady_clock;
constexpr double nan = std::numeric_limits<double>::quiet_NaN();

// Thrown through the engine's progress callback to stop a side-by-side packing after another
// repetition failed.
struct Cancelled {};

double seconds_since(clock_type::time_point start) { return std::chrono::duration<double>(clock_type::now() - start).count(); }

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

EstimateEvent event_of(EstimateEventKind kind, const FractionTask& task) {
  EstimateEvent e{};
  e.kind = kind;
  e.repetition = task.repetition, e.position = task.position, e.count = task.count, e.fraction = &task.fraction;
  return e;
}

}  // namespace

void check_estimate_options(const Setup& setup, const EstimateOptions& options) {
  if (options.repetitions < 1) throw std::invalid_argument("--repeat: R must be at least 1");
  if (options.skip && !(options.skip_bound > 0.0 && options.skip_bound <= 1.0))
    throw std::invalid_argument("--skip-bound: b must lie in (0, 1]");
  if (setup.nonempty().empty()) throw std::invalid_argument("estimate: the setup has no non-empty fraction");
  if (options.jobs < 1) throw std::invalid_argument("--jobs: at least 1");
  if (std::min(options.jobs, options.repetitions) > 1 && options.packing.threads < 1)
    throw std::invalid_argument("estimate: repetitions side by side need the threads per packing set (packing.threads > 0)");
}

namespace {

// One repetition: its fractions in increasing size, each threshold from the ones before
// (docs/method.md §4–§5).
RepetitionOutcome run_repetition(const FractionRunner& runner, const Setup& setup, const EstimateOptions& options, int r) {
  const auto start = clock_type::now();
  const auto fractions = setup.nonempty();
  RepetitionOutcome rep;
  rep.repetition = r;
  FractionTask task;
  task.seed = options.seed, task.repetition = r, task.count = static_cast<int>(fractions.size());
  // The skip bound b in use: lowered to the smallest local density packed so far in this
  // repetition, so that skipping stays exact for mixtures whose fractions pack far looser than b.
  task.skip_bound = options.skip_bound;
  for (int pos = 0; pos < task.count; ++pos) {
    task.fraction = *fractions[static_cast<std::size_t>(pos)];
    task.position = pos + 1;
    FractionOutcome o = runner.run_fraction(task);
    if (o.status == FractionStatus::packed && o.local_density > 0.0) task.skip_bound = std::min(task.skip_bound, o.local_density);
    task.container_before = o.container;
    task.volume_before += o.volume;
    rep.fractions.push_back(std::move(o));
  }
  rep.estimate = packing_estimate(task.volume_before, task.container_before);  // Φ̂ = ΣV_i / C_{1..m}
  rep.seconds = seconds_since(start);
  return rep;
}

// Runs repetition r and reports it once it is in its place in the result.
void run_and_keep(const FractionRunner& runner, EstimateResult& result, int r) {
  auto& kept = result.repetitions[static_cast<std::size_t>(r)];
  kept = run_repetition(runner, result.setup, result.options, r);
  EstimateEvent done{};
  done.kind = EstimateEventKind::repetition_finished;
  done.repetition = r, done.position = done.count = static_cast<int>(kept.fractions.size());
  done.repetition_outcome = &kept;
  runner.emit(done);
}

// Side by side (docs/method.md §6): each worker takes the next repetition not yet begun. The
// first error stops the others at their next progress report; it is rethrown once all stopped.
void run_repetitions(const FractionRunner& runner, EstimateResult& result) {
  const int repetitions = result.options.repetitions, jobs = result.options.jobs;
  result.repetitions.resize(static_cast<std::size_t>(repetitions));
  if (jobs == 1) {
    for (int r = 0; r < repetitions; ++r) run_and_keep(runner, result, r);
    return;
  }
  std::atomic<int> next{0};
  std::exception_ptr error;
  std::vector<std::thread> workers;
  for (int w = 0; w < jobs; ++w)
    workers.emplace_back([&] {
      for (int r = next++; r < repetitions && !runner.cancelled(); r = next++) {
        try {
          run_and_keep(runner, result, r);
        } catch (const Cancelled&) {
          return;
        } catch (...) {
          const std::lock_guard lock(runner.hook_mutex());
          if (!error) error = std::current_exception();
          runner.cancel();
          return;
        }
      }
    });
  for (auto& w : workers) w.join();
  if (error) std::rethrow_exception(error);
}

// The skip rule is exact only while local densities stay above b (docs/method.md §5): say so
// when a packed fraction falls below it.
std::optional<std::string> skip_bound_note(const EstimateResult& result) {
  if (!result.options.skip) return std::nullopt;
  double lowest = 1.0;
  int below = 0;
  for (const auto& rep : result.repetitions)
    for (const auto& o : rep.fractions)
      if (o.status == FractionStatus::packed && o.local_density < result.options.skip_bound) ++below, lowest = std::min(lowest, o.local_density);
  if (below == 0) return std::nullopt;
  return std::to_string(below) + " packed fraction(s) have local density below the skip bound b = " + std::to_string(result.options.skip_bound) +
         " (lowest " + std::to_string(lowest) +
         "): b was lowered to the lowest local density packed so far for the later skip decisions;"
         " skipping is exact only if no skipped fraction packs looser still — check with --no-skip";
}

// Φ̂ rests on the last controlling fraction j (C_{1..m} = C_j⁺ + V_{j+1} + … + V_m). When its
// window leaves coarser classes out of its sample, so are their walls, which loosen the fines:
// the window is the method's main approximation (docs/method.md §2), and a wider one lowers Φ̂.
std::vector<std::string> window_notes(const EstimateResult& result) {
  std::vector<std::string> notes;
  const Setup& setup = result.setup;
  if (setup.no_boundary) return notes;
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
         << "--dmax-over-l) lowers such estimates (" << window_effect_text() << ")";
    notes.push_back(note.str());
  }
  return notes;
}

FractionSummary summary_of(const EstimateResult& result, std::size_t pos) {
  FractionSummary s;
  s.fraction = result.repetitions.front().fractions[pos].fraction;
  std::vector<double> local, partial;
  for (const auto& rep : result.repetitions) {
    const auto& o = rep.fractions[pos];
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
  return s;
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

FractionRunner::FractionRunner(const NumberDistribution& psd, const EstimateOptions& options, const EstimateHooks& hooks, int jobs)
    : psd_(psd), options_(options), hooks_(hooks), packer_(hooks.packer ? hooks.packer : default_packer()), jobs_(jobs) {}

void FractionRunner::emit(const EstimateEvent& e) const {
  if (!hooks_.on_event) return;
  const std::lock_guard lock(hook_mutex_);
  hooks_.on_event(e);
}

void FractionRunner::stop_if_asked() const {
  if (options_.stop && options_.stop->load()) throw EstimateInterrupted("interrupted");
}

// The sample's terms: counts, volumes, w_i, V_i and A_i = C_{1..i−1} + V_i.
FractionOutcome FractionRunner::sample_terms(const FractionTask& task, const FractionSample& sample) const {
  const FractionSetup& f = task.fraction;
  FractionOutcome o;
  o.repetition = task.repetition;
  o.fraction = f.index;
  o.offset = sampling_offset(task.seed, task.repetition, f.index);
  o.packing_seed = packing_seed(task.seed, task.repetition, f.index);
  o.active = sample.active_count;
  o.boundary = sample.boundary_count();
  o.p = f.p;
  o.v_active = sample.v_active;
  o.v_boundary = sample.v_boundary;
  o.sample_d_min = sample.diameter.front();
  o.sample_d_max = sample.diameter.back();
  o.weight = fraction_weight(f.p, o.active);      // w_i = p_i/L_i
  o.volume = o.weight * o.v_active;               // V_i = w_i·V_act
  o.threshold = task.container_before + o.volume;  // A_i = C_{1..i−1} + V_i
  return o;
}

// A kept packing, after checking it was made from the very same sample and threshold.
void FractionRunner::resume(FractionOutcome& o, const FractionOutcome& kept) const {
  if (kept.active != o.active || kept.v_active != o.v_active || kept.v_boundary != o.v_boundary || kept.target_density != o.target_density)
    throw std::runtime_error("--resume: " + hooks_.store->where(o.repetition, o.fraction) +
                             " was computed from another sample or skip threshold; refusing to mix results (remove the directory to start over)");
  copy_packing_results(o, kept);
  o.resumed = true;
}

kernels::PackingOptions FractionRunner::packing_options(const FractionOutcome& o, const FractionTask& task) const {
  kernels::PackingOptions k = options_.packing;
  k.seed = o.packing_seed;
  k.target_density = o.target_density;
  if (hooks_.on_event || jobs_ > 1 || options_.stop)
    k.progress = [this, &task](const kernels::PackingProgress& p) {
      if (cancelled_) throw Cancelled{};  // another repetition failed
      stop_if_asked();
      if (!hooks_.on_event) return;
      EstimateEvent e = event_of(EstimateEventKind::packing_progress, task);
      e.progress = &p;
      emit(e);
    };
  return k;
}

void copy_packing_results(FractionOutcome& o, const FractionOutcome& from) {
  o.status = from.status;
  o.container_volume = from.container_volume;
  o.box_length = from.box_length;
  o.packing_density = from.packing_density;
  o.max_relative_overlap = from.max_relative_overlap;
  o.seconds = from.seconds;
  o.steps = from.steps;
  o.annealed = from.annealed;
  o.device = from.device;
  o.warnings = from.warnings;
}

// The engine's results of one packing in its outcome: aborted when it reached a target it was given.
void record_packing(FractionOutcome& o, const kernels::Packing& packing, double target_density) {
  o.status = packing.reached_target && target_density > 0 ? FractionStatus::aborted : FractionStatus::packed;
  o.box_length = packing.box_length;
  o.container_volume = packing.box_length * packing.box_length * packing.box_length;  // C(z) = L³
  o.packing_density = packing.packing_density;
  o.max_relative_overlap = packing.max_relative_overlap;
  o.steps = packing.steps;
  o.annealed = packing.annealed;
  o.device = packing.device;
  o.warnings = packing.warnings;
}

// A fresh packing: the engine's results, kept in the store and handed to the snapshot writer.
void FractionRunner::pack(FractionOutcome& o, const FractionTask& task, const FractionSample& sample) const {
  const auto start = clock_type::now();
  const kernels::Packing packing = packer_(sample.diameter, packing_options(o, task));
  o.seconds = seconds_since(start);
  record_packing(o, packing, o.target_density);
  if (hooks_.store) hooks_.store->save(o);
  if (hooks_.on_packing) {
    const std::lock_guard lock(hook_mutex_);  // snapshot writers (HDF5) are not thread-safe
    hooks_.on_packing(FractionPacking{task.fraction, sample, packing, o});
  }
}

FractionNeed fraction_need(const FractionOutcome& terms, const FractionTask& task, const EstimateOptions& options) {
  FractionNeed need;
  need.threshold = task.container_before + terms.volume;  // A_i = C_{1..i−1} + V_i
  if (!options.skip || task.position == 1) return need;  // C_{1..1} = C_1⁺: nothing to skip or abort on
  if (should_skip(need.threshold, terms.volume, task.skip_bound)) {
    need.skip = true;
    return need;
  }
  const double target = abort_density(terms.v_active, terms.v_boundary, need.threshold, terms.weight);
  if (target < 1.0) need.target_density = target;  // ≥ 1 can never be reached: no abort
  return need;
}

FractionOutcome FractionRunner::sample_terms(const FractionTask& task) const {
  const FractionSample sample = make_fraction_sample(psd_, task.fraction, task.fraction.n, sampling_offset(task.seed, task.repetition, task.fraction.index));
  return sample_terms(task, sample);
}

// Sample, skip or (resume or pack, with the abort target), then the recursion step
// C_{1..i} = max(C_i⁺, A_i) (docs/method.md §4–§5).
FractionOutcome FractionRunner::run_fraction(const FractionTask& task) const {
  stop_if_asked();
  const FractionSample sample = make_fraction_sample(psd_, task.fraction, task.fraction.n, sampling_offset(task.seed, task.repetition, task.fraction.index));
  return complete(sample_terms(task, sample), task, [&](FractionOutcome& o) { pack(o, task, sample); });
}

FractionOutcome FractionRunner::run_fraction(const FractionTask& task, FractionOutcome terms, const std::function<void(FractionOutcome&)>& packed) const {
  return complete(std::move(terms), task, [&](FractionOutcome& o) {
    packed(o);
    if (hooks_.store) hooks_.store->save(o);
  });
}

FractionOutcome FractionRunner::complete(FractionOutcome o, const FractionTask& task, const std::function<void(FractionOutcome&)>& pack_it) const {
  EstimateEvent started = event_of(EstimateEventKind::fraction_started, task);
  const FractionNeed need = fraction_need(o, task, options_);
  o.threshold = need.threshold;  // terms may have been sampled for another state (MPI farm)
  RecursionStep step;
  if (need.skip) {
    o.status = FractionStatus::skipped;
    o.container_volume = o.container_plus = o.local_density = o.packing_density = o.box_length = o.dmax_over_l = nan;
    o.max_relative_overlap = nan;
    started.note = "skip";
    emit(started);
    step = floating_step(task.container_before, o.volume);
  } else {
    o.target_density = need.target_density;
    const std::optional<FractionOutcome> kept = hooks_.store ? hooks_.store->load(task.repetition, task.fraction.index) : std::nullopt;
    started.note = kept ? "resume" : o.target_density > 0 ? "pack, abort at phi >= " + std::to_string(o.target_density) : "pack";
    if (kept) resume(o, *kept);
    emit(started);
    if (!kept) pack_it(o);
    const FractionTerms terms = fraction_terms(o.p, o.active, o.v_active, o.v_boundary, o.container_volume);
    o.container_plus = terms.container;
    o.local_density = terms.local_density;
    o.dmax_over_l = o.sample_d_max / o.box_length;
    // Aborted at a valid state with C_i⁺ ≤ A_i: C_{1..i} = A_i exactly (docs/method.md §5).
    step = o.status == FractionStatus::aborted ? floating_step(task.container_before, o.volume)
                                               : recursion_step(task.container_before, o.volume, terms.container);
  }
  o.branch = step.branch;
  o.container = step.container;
  o.partial_estimate = packing_estimate(task.volume_before + o.volume, step.container);
  EstimateEvent finished = event_of(EstimateEventKind::fraction_finished, task);
  finished.outcome = &o;
  emit(finished);
  return o;
}

void summarise(EstimateResult& result) {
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
  const std::size_t count = result.repetitions.empty() ? 0 : result.repetitions.front().fractions.size();
  for (std::size_t pos = 0; pos < count; ++pos) result.fractions.push_back(summary_of(result, pos));
}

std::vector<std::string> estimate_notes(const EstimateResult& result) {
  std::vector<std::string> notes;
  if (auto note = skip_bound_note(result)) notes.push_back(*note);
  for (auto& note : window_notes(result)) notes.push_back(std::move(note));
  return notes;
}

EstimateResult estimate(const NumberDistribution& psd, const Setup& setup, const EstimateOptions& options, const EstimateHooks& hooks) {
  check_estimate_options(setup, options);
  const auto start = clock_type::now();
  EstimateResult result;
  result.distribution = psd;
  result.setup = setup;
  result.options = options;
  result.options.jobs = std::min(options.jobs, options.repetitions);  // as run: never more than the repetitions
  result.options.packing.progress = nullptr;
  if (hooks.store) result.resume_dir = hooks.store->location();
  const FractionRunner runner(psd, options, hooks, result.options.jobs);
  run_repetitions(runner, result);
  summarise(result);
  result.notes = estimate_notes(result);
  result.seconds = seconds_since(start);
  return result;
}

}  // namespace resos
