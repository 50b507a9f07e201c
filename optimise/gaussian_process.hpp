#pragma once
// The Gaussian-process model of the Bayesian search (docs/optimise.md, "Search"): RESOS
// evaluations as noisy observations of a smooth density over the share space. Matérn 5/2 kernel
// on the shares as fractions of the total, a constant prior mean (the evaluations' mean), and a
// nugget per evaluation from its standard error; length scale and signal variance by maximum
// marginal likelihood over a small grid (8–16 points cannot learn more).
#include <optional>
#include <vector>

#include "optimise/share_space.hpp"

namespace resos::optimise {

struct Observation {
  Shares shares;
  double density = 0;
  double noise_variance = 0;  // the nugget: the evaluation's SE²
};

struct Posterior {
  double mean = 0;
  double variance = 0;  // of the density itself, without the nugget
};

class GaussianProcess {
 public:
  Posterior operator()(const Shares& shares) const;
  double length_scale = 0;     // in fractions of the total (a distance of 1: the whole simplex edge)
  double signal_variance = 0;
  double prior_mean = 0;
  double total = 100;
  double log_likelihood = 0;

 private:
  friend std::optional<GaussianProcess> fit_gaussian_process(const std::vector<Observation>&, double);
  double covariance(const Shares& a, const Shares& b) const;
  std::vector<Shares> points_;
  std::vector<double> weights_;   // K⁻¹ (y − mean)
  std::vector<double> cholesky_;  // lower triangle of K = L Lᵀ, row-major n × n
};

// The process with the likeliest hyperparameters; nullopt without observations.
std::optional<GaussianProcess> fit_gaussian_process(const std::vector<Observation>& observations, double total);

// The nuggets of evaluations with standard errors `se` (NaN where R = 1): each SE², but at least
// a quarter of the median SE² (an SE of R = 2 has one degree of freedom and can be far too small);
// the median alone where an SE is missing, and `fallback`² when none is known.
std::vector<double> nuggets(const std::vector<double>& se, double fallback);

// Expected improvement over `incumbent` of a posterior (the acquisition of the Bayesian search).
double expected_improvement(const Posterior& p, double incumbent);

}  // namespace resos::optimise
