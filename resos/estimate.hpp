#pragma once
// The RESOS estimate (docs/method.md §4–§6): for each repetition, the non-empty fractions in
// increasing size are sampled, packed (or skipped / aborted, docs/method.md §5) and combined by
// the recursion. One fraction is one `run_fraction` call on plain values.
//
// The engine is reached through a `Packer` (default: kernels::pack), so tests inject a fake
// one. A `ResultStore` (io::ResumeStore on disk) keeps each finished packing as it completes;
// rerunning with the same store redoes only the missing packings and gives the identical
// estimate. Snapshot writing and progress reporting are callbacks: the CLI wires them to io/
// and the terminal.
#include <atomic>
#include <cstdint>
#include <functional>
#include <mutex>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

#include "kernels/packing.hpp"
#include "resos/fraction_sample.hpp"
#include "resos/number_distribution.hpp"
#include "resos/recursion.hpp"
#include "resos/setup.hpp"

namespace resos {

inline constexpr double default_skip_bound = 0.4;  // b, lower bound on local densities (docs/method.md §5)

enum class FractionStatus {
  packed,   // jammed packing, C(z) measured
  aborted,  // compression stopped at C_i⁺ ≤ A_i (docs/method.md §5): C_{1..i} = A_i exactly
  skipped,  // A_i ≥ V_i/b: not packed (docs/method.md §5)
};
const char* to_string(FractionStatus status);

struct EstimateOptions {
  int repetitions = 1;                 // R
  std::uint64_t seed = 1;              // fixes every sample and packing
  bool skip = true;                    // skip and abort (docs/method.md §5); false: pack every fraction fully
  double skip_bound = default_skip_bound;
  kernels::PackingOptions packing;     // engine settings; seed, target_density, progress are set per packing
  // Repetitions packed side by side (docs/method.md §6), each packing with packing.threads threads (then > 0:
  // a worker thread has no OpenMP default to fall back on). The repetitions are independent, so
  // the estimate equals that of one job with the same packing.threads, bit for bit.
  int jobs = 1;
  // Raised from outside (the CLI's SIGINT/SIGTERM handler) to stop the run: estimate() throws
  // EstimateInterrupted at the next fraction or progress report of a packing. Null: never.
  const std::atomic<bool>* stop = nullptr;
};

// Thrown when EstimateOptions::stop was raised. The packings finished before are in the result
// store; the one in progress is lost.
struct EstimateInterrupted : std::runtime_error {
  using std::runtime_error::runtime_error;
};

using Packer = std::function<kernels::Packing(std::span<const double> diameters, const kernels::PackingOptions& options)>;
// kernels::pack
Packer default_packer();

// One fraction of one repetition.
struct FractionOutcome {
  int repetition = 0;                 // 0-based
  int fraction = 0;                   // FractionSetup::index (1-based, empty ones counted)
  FractionStatus status = FractionStatus::packed;
  Branch branch = Branch::controlling;
  std::size_t active = 0;             // L_i
  std::size_t boundary = 0;
  double p = 0;                       // p_i
  double weight = 0;                  // w_i = p_i / L_i
  double v_active = 0, v_boundary = 0;
  double volume = 0;                  // V_i = w_i·V_act
  double threshold = 0;               // A_i = C_{1..i−1} + V_i
  double target_density = 0;          // abort target given to the engine (0: none)
  double container_volume = 0;        // C(z) = L³ (NaN if skipped)
  double container_plus = 0;          // C_i⁺ = w_i·(C(z) − V_bnd) (NaN if skipped)
  double container = 0;               // C_{1..i}
  double local_density = 0;           // V_act/(C(z) − V_bnd) (NaN if skipped; a lower bound if aborted)
  double partial_estimate = 0;        // (V_1 + … + V_i)/C_{1..i}
  double packing_density = 0;         // of the returned state (NaN if skipped)
  double box_length = 0;              // L (NaN if skipped)
  double dmax_over_l = 0;             // largest sphere of the sample / L (NaN if skipped)
  double sample_d_min = 0, sample_d_max = 0;
  double max_relative_overlap = 0;    // from the engine's verification pass
  double offset = 0;                  // sampling offset u
  std::uint64_t packing_seed = 0;
  double seconds = 0;                 // packing time (as recorded when resumed)
  long steps = 0;
  bool annealed = false;              // the engine used its annealed settle (PackingOptions::anneal)
  bool resumed = false;               // read from the result store
  std::string device;
  std::vector<std::string> warnings;
};

// Keeps each fresh packing of an estimate so that a rerun redoes only the missing ones. The
// method knows only this interface; io::ResumeStore implements it as a resume directory.
// With jobs > 1, load and save are called from several threads (distinct fractions).
class ResultStore {
 public:
  virtual ~ResultStore() = default;
  // The kept packing of (repetition, fraction), if any: the sample terms it was packed from
  // (active, v_active, v_boundary, target_density) and the packing's results, resumed = true.
  virtual std::optional<FractionOutcome> load(int repetition, int fraction) const = 0;
  virtual void save(const FractionOutcome& outcome) const = 0;
  // Names the kept packing of (repetition, fraction) in messages (a file, for io::ResumeStore).
  virtual std::string where(int repetition, int fraction) const = 0;
  // Where the packings are kept (the resume directory), for the report and the JSON.
  virtual std::string location() const = 0;
};

struct RepetitionOutcome {
  int repetition = 0;
  double estimate = 0;                // Φ̂ = ΣV_i / C_{1..m}
  double seconds = 0;
  std::vector<FractionOutcome> fractions;  // non-empty fractions in increasing size
};

// One fraction over all repetitions: mean ± standard error.
struct FractionSummary {
  int fraction = 0;
  int packed = 0, aborted = 0, skipped = 0, controlling = 0;
  double local_density_mean = 0, local_density_stderr = 0;  // over fully packed repetitions (NaN if none / one)
  double partial_estimate_mean = 0, partial_estimate_stderr = 0;
  double seconds = 0;                 // packing time summed over repetitions
};

// The MPI task farm's facts (docs/cluster.md): ranks, packings handed out, those run ahead of
// their bound, used or redone, and the packing time they took.
struct FarmStats {
  int ranks = 0;
  int jobs = 0;                   // packings handed out
  int ahead = 0;                  // of them started ahead of their bound
  int ahead_used = 0;             // ahead packings that were the one-process packing
  int redone = 0;                 // packings discarded or abandoned (their work lost)
  double seconds_ahead_used = 0;  // packing time of the used ahead packings (off the critical path)
  double seconds_lost = 0;        // packing time of the discarded and abandoned ones
};

struct EstimateResult {
  NumberDistribution distribution;    // the inputs of the run: distribution, setup, options
  Setup setup;
  EstimateOptions options;            // as run: jobs at most R, progress callback cleared
  std::vector<RepetitionOutcome> repetitions;
  std::vector<FractionSummary> fractions;
  double mean = 0;                    // mean Φ̂ over repetitions
  double standard_error = 0;          // its standard error s/√R (NaN for R = 1)
  int packed = 0, aborted = 0, skipped = 0, resumed = 0;
  double packing_seconds = 0;         // packing time of this run (resumed packings excluded)
  // Estimated time skip and abort saved: skipped × t̄ + Σ_aborted max(0, t̄ − t), t̄ the mean time
  // of the fully packed fractions (0 when none was packed fully).
  double seconds_saved = 0;
  double seconds = 0;                 // wall time of the whole estimate
  std::string resume_dir;             // ResultStore::location() (empty: no store)
  std::vector<std::string> notes;     // e.g. packed local densities below the skip bound b
  std::optional<FarmStats> farm;      // set by the MPI task farm with more than one rank
};

enum class EstimateEventKind { fraction_started, fraction_finished, repetition_finished, packing_progress };

struct EstimateEvent {
  EstimateEventKind kind;
  int repetition = 0;                 // 0-based
  int position = 0;                   // 1-based among the non-empty fractions
  int count = 0;                      // non-empty fractions
  const FractionSetup* fraction = nullptr;
  const FractionOutcome* outcome = nullptr;        // fraction_finished
  const RepetitionOutcome* repetition_outcome = nullptr;  // repetition_finished
  const kernels::PackingProgress* progress = nullptr;     // packing_progress
  std::string note;                   // fraction_started: "skip", "pack", "abort at φ ≥ …", "resume"
};

// What a fresh packing hands to a snapshot writer.
struct FractionPacking {
  const FractionSetup& fraction;
  const FractionSample& sample;
  const kernels::Packing& packing;
  const FractionOutcome& outcome;
};

struct EstimateHooks {
  Packer packer;                                            // empty: default_packer()
  std::function<void(const FractionPacking&)> on_packing;   // after each fresh packing (snapshots)
  std::function<void(const EstimateEvent&)> on_event;       // progress / report
  const ResultStore* store = nullptr;                       // null: nothing kept, nothing resumed
};

// One fraction of one repetition in plain values: what run_fraction needs from the setup and
// from the fractions before it (so that the call can run on its own: a thread, or an MPI rank).
struct FractionTask {
  FractionSetup fraction;          // its setup (fraction.n: spheres in its sample)
  std::uint64_t seed = 1;          // the estimate's seed: with (repetition, index) fixes sample and packing
  int repetition = 0;              // 0-based
  int position = 1;                // 1-based among the non-empty fractions (1: nothing to skip or abort on)
  int count = 1;                   // non-empty fractions
  double container_before = 0;     // C_{1..i−1}
  double volume_before = 0;        // V_1 + … + V_{i−1}
  double skip_bound = 0;           // b in use: lowered to the smallest local density packed before
};

// What a fraction needs once the state before it is known (docs/method.md §5): skipped, or
// packed with the abort target (0: none). Taken from the sample's terms o.volume, o.v_active,
// o.v_boundary, o.weight and the task's C_{1..i−1} and b.
struct FractionNeed {
  bool skip = false;
  double target_density = 0;
  double threshold = 0;  // A_i = C_{1..i−1} + V_i
};
FractionNeed fraction_need(const FractionOutcome& terms, const FractionTask& task, const EstimateOptions& options);

// Runs single fractions of an estimate: samples, skips or aborts, resumes from the store or
// packs, applies the recursion step and reports the events. Holds what the fractions of one
// estimate share: the distribution, the options, the hooks, one lock for the hooks (events,
// snapshots and progress one at a time) and the cancel flag of side-by-side repetitions.
// It keeps references: psd, options and hooks must outlive it.
class FractionRunner {
 public:
  // jobs: repetitions in flight side by side (then the packings poll the cancel flag).
  FractionRunner(const NumberDistribution& psd, const EstimateOptions& options, const EstimateHooks& hooks, int jobs = 1);
  FractionOutcome run_fraction(const FractionTask& task) const;
  // run_fraction for a packing done elsewhere (an MPI rank): `terms` from sample_terms(task);
  // `packed` gives the engine's results of this sample at the fraction's target (called only
  // when the fraction is neither skipped nor kept in the store). The result is saved to the store.
  FractionOutcome run_fraction(const FractionTask& task, FractionOutcome terms, const std::function<void(FractionOutcome&)>& packed) const;
  // The sample of the task and its terms (no events): FractionOutcome up to A_i.
  FractionOutcome sample_terms(const FractionTask& task) const;
  const ResultStore* store() const { return hooks_.store; }

  void emit(const EstimateEvent& event) const;  // to hooks.on_event, under the lock
  void stop_if_asked() const;                   // throws EstimateInterrupted once options.stop is raised
  // Stops the packings in flight at their next progress report (by an exception the estimate's
  // loop catches).
  void cancel() const { cancelled_ = true; }
  bool cancelled() const { return cancelled_; }
  std::mutex& hook_mutex() const { return hook_mutex_; }

 private:
  FractionOutcome sample_terms(const FractionTask& task, const FractionSample& sample) const;
  FractionOutcome complete(FractionOutcome o, const FractionTask& task, const std::function<void(FractionOutcome&)>& pack_it) const;
  void resume(FractionOutcome& o, const FractionOutcome& kept) const;
  void pack(FractionOutcome& o, const FractionTask& task, const FractionSample& sample) const;
  kernels::PackingOptions packing_options(const FractionOutcome& o, const FractionTask& task) const;

  const NumberDistribution& psd_;
  const EstimateOptions& options_;
  const EstimateHooks& hooks_;
  Packer packer_;
  int jobs_;
  mutable std::mutex hook_mutex_;
  mutable std::atomic<bool> cancelled_{false};
};

// Throws std::invalid_argument for options the estimate refuses (R < 1, b outside (0, 1], no
// non-empty fraction, jobs < 1, side-by-side repetitions without packing.threads).
void check_estimate_options(const Setup& setup, const EstimateOptions& options);

// Runs the estimate. Throws std::invalid_argument for bad options (check_estimate_options),
// std::runtime_error for a kept packing of another sample or other inputs, and lets the packer's errors through (results
// finished before are already in the store; with jobs > 1 the packings still running are
// stopped at their next progress report). With jobs > 1 the packer, the hooks and the events
// are called from several threads: events, snapshots and progress reports one at a time
// (under one lock), packers side by side.
EstimateResult estimate(const NumberDistribution& psd, const Setup& setup, const EstimateOptions& options, const EstimateHooks& hooks = {});

// The summary of finished repetitions (counts, mean ± standard error, per-fraction statistics,
// time saved) and the notes on the skip bound and the boundary windows.
void summarise(EstimateResult& result);

// Copies the engine's results of a packing into its outcome (status aborted when it reached
// target_density > 0, else packed; C(z) = L³): for run_fraction and the task farm's ranks.
void record_packing(FractionOutcome& o, const kernels::Packing& packing, double target_density);
// Copies a packing's results (status, C(z), L, φ, overlap, time, steps, device, warnings) from
// another outcome of the same fraction: a kept one when resuming, a rank's in the task farm.
void copy_packing_results(FractionOutcome& o, const FractionOutcome& from);
std::vector<std::string> estimate_notes(const EstimateResult& result);

}  // namespace resos
