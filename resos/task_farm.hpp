#pragma once
// The estimate's packings as a task farm (docs/cluster.md, docs/method.md §6): the scheduler
// of the (repetition, fraction) packings, free of MPI so that tests and the simulation of
// bench/farm_simulation.cpp drive the very same code.
//
// A fraction depends on the ones before it in its repetition only through the state
// (C_{1..i−1}, ΣV, b) that fixes its skip decision and abort target (docs/method.md §5). The
// farm applies results strictly in order, so the estimate is that of one process. Free ranks
// may run a packing ahead of its bound, with the target of a guess: every fraction between the
// last applied one and it floats (C_{1..j} = A_j), or, where a guess of a controlling fraction
// is in the way, no target. When the bound is known the result is used only if it is exactly
// the packing of the one-process run: run with the same target, or one whose largest density
// tried (kernels::Packing::peak_density) stayed below both targets; otherwise it is redone.
#include <cstdint>
#include <functional>
#include <optional>
#include <set>
#include <utility>
#include <vector>

#include "resos/estimate.hpp"

namespace resos {

// What a fraction takes from the ones before it in its repetition.
struct ChainState {
  double container_before = 0;  // C_{1..i−1}
  double volume_before = 0;     // V_1 + … + V_{i−1}
  double skip_bound = 0;        // b in use
  bool operator==(const ChainState&) const = default;
};

// One packing handed to a rank.
struct FarmJob {
  std::uint64_t id = 0;
  int repetition = 0;        // 0-based
  int position = 1;          // 1-based among the non-empty fractions
  double target_density = 0; // abort target (0: none)
  bool ahead = false;        // started before its bound was known
};

// What a rank hands back.
struct FarmPacking {
  FarmJob job;
  bool abandoned = false;    // stopped (bound passed, no longer needed) or failed while ahead
  std::string error;         // the engine's error of a job that was not ahead
  FractionOutcome outcome;   // the engine's results: status, container_volume, box_length, … seconds
  double peak_density = 0;   // kernels::Packing::peak_density
};

// Whether `p` is the packing a run with target `target` (0: none) gives.
bool usable_for(const FarmPacking& p, double target);

// The method behind the farm: the estimate's FractionRunner, or recorded outcomes (simulation).
class FarmMethod {
 public:
  virtual ~FarmMethod() = default;
  struct Need {
    enum Kind { pack, skip, kept } kind = pack;  // kept: in the result store already
    double target_density = 0;
    double volume = 0;                           // V_i
  };
  // The fraction's need in the state before it (a guess unless `real`).
  virtual Need need(int repetition, int position, const ChainState& before, bool real) = 0;
  // Applies the fraction in order (packing: null when skipped or kept); the state after it.
  virtual ChainState apply(int repetition, int position, const ChainState& before, const FarmPacking* packing) = 0;
};

class TaskFarm {
 public:
  // `count` fractions per repetition; `initial` the state before the first fraction.
  // `ranks`: packings in flight at most (to make room for bounded packings by stopping ahead ones).
  TaskFarm(FarmMethod& method, int repetitions, int count, ChainState initial, int ranks, bool run_ahead = true);

  std::optional<FarmJob> next_job();  // for a free rank: a bounded packing, else one ahead; none: wait
  void finished(const FarmPacking& packing);
  // Jobs in flight that are no longer needed (to stop), and bounds now known for ahead jobs in
  // flight (a rank stops once its φ passes the bound: its packing cannot be used).
  std::vector<std::uint64_t> take_stops() { return std::exchange(stops_, {}); }
  std::vector<std::pair<std::uint64_t, double>> take_bounds() { return std::exchange(bounds_, {}); }
  bool done() const;
  const FarmStats& stats() const { return stats_; }
  int applied(int repetition) const { return chains_[static_cast<std::size_t>(repetition)].frontier; }

 private:
  using Need = FarmMethod::Need;
  struct Slot {
    std::optional<FarmJob> running;
    std::optional<FarmPacking> result;
    bool bounded_ready = false;       // its bound is known and a bounded job is to be run
    bool bound_sent = false;          // the running ahead job was told its bound
    bool kept = false;                // in the result store: nothing to run ahead
    std::optional<ChainState> guessed_skip;  // not run ahead: skipped under this guess
  };
  struct Chain {
    int frontier = 0;                 // 0-based: the next position to apply
    ChainState state;                 // before the frontier
    std::optional<Need> need;         // the frontier's real need
    std::vector<Slot> slots;
  };
  void advance(int r);
  bool apply_frontier(int r);
  void review_ahead(int r);
  std::optional<ChainState> guess(int r, int pos);
  bool floats_probably(int pos) const { return pos > 0 && !controlled_.count(pos); }
  std::optional<FarmJob> bounded_job();
  std::optional<FarmJob> ahead_job();
  FarmJob make_job(int r, int pos, double target, bool ahead);
  void stop_running(Slot& slot);
  void discard(Slot& slot);
  void make_room();

  FarmMethod& method_;
  std::vector<Chain> chains_;
  int count_;
  int ranks_;
  bool run_ahead_;
  int busy_ = 0;              // jobs handed out and not yet back
  std::set<std::uint64_t> stopped_;  // stopped jobs not yet back
  std::uint64_t next_id_ = 1;
  std::set<int> controlled_;  // positions seen controlling (or changing b) in some repetition
  std::vector<std::uint64_t> stops_;
  std::vector<std::pair<std::uint64_t, double>> bounds_;
  FarmStats stats_;
};

// The estimate as a farm: the FarmMethod of FractionRunner on rank 0 (events, resume store,
// recursion), and the EstimateResult once the farm is done.
class EstimateFarm final : public FarmMethod {
 public:
  EstimateFarm(const NumberDistribution& psd, const Setup& setup, const EstimateOptions& options, const EstimateHooks& hooks);
  Need need(int repetition, int position, const ChainState& before, bool real) override;
  ChainState apply(int repetition, int position, const ChainState& before, const FarmPacking* packing) override;
  ChainState initial() const { return {0.0, 0.0, options_.skip_bound}; }
  int count() const { return static_cast<int>(fractions_.size()); }
  const FractionRunner& runner() const { return runner_; }
  // The result as estimate() builds it (summary, notes); `seconds` the wall time.
  EstimateResult result(const FarmStats& stats, int ranks, double seconds);

 private:
  FractionTask task(int repetition, int position, const ChainState& before) const;
  const FractionOutcome& terms(int repetition, int position);
  bool kept(int repetition, int position);  // in the result store (asked once)

  const NumberDistribution& psd_;
  const Setup& setup_;
  EstimateOptions options_;
  std::vector<const FractionSetup*> fractions_;
  FractionRunner runner_;
  std::vector<std::vector<std::optional<FractionOutcome>>> terms_;  // sampled once per packing
  std::vector<std::vector<signed char>> kept_;                       // −1: not asked yet
  std::vector<RepetitionOutcome> repetitions_;
};

// A rank's work: the job's sample packed with its target. `keep_going(φ)` is asked at the
// engine's progress reports; false abandons the packing. An engine error of an ahead job
// abandons it; of a bounded job it is returned in FarmPacking::error.
FarmPacking pack_farm_job(const NumberDistribution& psd, const Setup& setup, const EstimateOptions& options, const FarmJob& job,
                          const Packer& packer, const std::function<bool(double)>& keep_going);

}  // namespace resos
