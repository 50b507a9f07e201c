#pragma once
// The estimate over MPI ranks (docs/cluster.md): rank 0 runs the TaskFarm (resos/task_farm.hpp)
// and packs too, in a thread of its own; every other rank packs the jobs it is sent. The
// messages are the JSON of io/farm_json.hpp. Only the main thread of a rank calls MPI.
#include <atomic>

#include "resos/estimate.hpp"

namespace resos::farm {

// Started by mpirun / srun (Open MPI's or PMI's environment): then MPI is initialised.
bool launched_by_mpi();

// MPI_Init_thread (funneled) for as long as it lives, then MPI_Finalize.
class MpiSession {
 public:
  MpiSession();
  ~MpiSession();
  MpiSession(const MpiSession&) = delete;
  MpiSession& operator=(const MpiSession&) = delete;
  int rank() const { return rank_; }
  int size() const { return size_; }

 private:
  int rank_ = 0, size_ = 1;
};

// Rank 0 of `ranks` (> 1): the estimate, its packings handed out to every rank (itself included)
// as they become free, the results applied in order. Bit for bit estimate()'s result with the
// same options; EstimateResult::farm holds the farm's facts. Throws as estimate() does.
EstimateResult farm_estimate(const NumberDistribution& psd, const Setup& setup, const EstimateOptions& options, const EstimateHooks& hooks,
                             int ranks);

// Tells ranks 1… that the estimate is over when it goes (whether rank 0 completed or failed).
class WorkersReleased {
 public:
  explicit WorkersReleased(int ranks) : ranks_(ranks) {}
  ~WorkersReleased();
  WorkersReleased(const WorkersReleased&) = delete;
  WorkersReleased& operator=(const WorkersReleased&) = delete;

 private:
  int ranks_;
};

// Ranks 1…: pack what rank 0 sends until it says the estimate is over (or `stop` is raised).
void serve_packings(const NumberDistribution& psd, const Setup& setup, const EstimateOptions& options);

}  // namespace resos::farm
