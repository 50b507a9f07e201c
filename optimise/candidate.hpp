#pragma once
// A candidate of the optimisation, evaluated (docs/optimise.md, "Evaluations"): the mixture with
// the candidate's shares → its number distribution → the setup → the RESOS estimate, every
// candidate with the same seed (common random numbers: the difference of two candidates has a
// smaller error than either estimate). The CPM surrogate gives the same candidate's density from
// the analytical model in microseconds.
#include <filesystem>
#include <optional>
#include <string>

#include "models/eigen_density.hpp"
#include "optimise/search.hpp"
#include "optimise/share_space.hpp"
#include "resos/estimate.hpp"
#include "resos/mixture.hpp"
#include "resos/setup.hpp"

namespace resos::optimise {

// Keeps each finished evaluation, so that an interrupted optimisation resumes; io::OptimiseStore
// implements it as a resume directory.
class EvaluationStore {
 public:
  virtual ~EvaluationStore() = default;
  virtual std::optional<Evaluation> load(const std::string& key) const = 0;
  virtual void save(const Evaluation& evaluation) const = 0;
  // Where the finished packings of the candidate `key` are kept while it is estimated.
  virtual std::filesystem::path packings(const std::string& key) const = 0;
};

// CPM (K = ∞, the virtual packing density, as the simulated packings are compared with) at a
// candidate's shares. Eigen-densities from the simulator (one engine packing per distinct class
// shape, kept in memory), or from the mixture file when `simulator` is null.
class CpmSurrogate {
 public:
  // Throws std::invalid_argument when the models cannot run on the mixture (e.g. an
  // eigen-density missing from the file).
  CpmSurrogate(const Mixture& mixture, const ShareSpace& space, models::EigenDensitySimulator* simulator);
  double operator()(const Shares& shares) const;

 private:
  const Mixture& mixture_;
  const ShareSpace& space_;
  models::EigenDensitySimulator* simulator_;
};

// The RESOS estimate of candidates with fixed setup and estimate options (the same seed for all).
// Keeps references: everything must outlive it.
class CandidateEstimator {
 public:
  CandidateEstimator(const Mixture& mixture, const ShareSpace& space, const SetupOptions& setup, const EstimateOptions& options,
                     const EstimateHooks& hooks, const EvaluationStore* store);
  // Reads the candidate back from the store when it was evaluated before; else estimates it,
  // resuming its finished packings, and saves it.
  Evaluation operator()(const Shares& shares) const;

 private:
  const Mixture& mixture_;
  const ShareSpace& space_;
  const SetupOptions& setup_;
  const EstimateOptions& options_;
  const EstimateHooks& hooks_;
  const EvaluationStore* store_;
};

}  // namespace resos::optimise
