#pragma once
// A number distribution over diameter (docs/mixture-format.md): classes (s_{ν-1}, s_ν] with probability p_ν,
// each represented by its right endpoint s_ν.
#include <cstddef>
#include <vector>

namespace resos {

struct NumberDistribution {
  std::vector<double> diameter;     // s_ν, strictly increasing, > 0
  std::vector<double> probability;  // p_ν ≥ 0, Σ p_ν = 1

  std::size_t size() const { return diameter.size(); }
  // F(t) = Σ_{s_ν ≤ t} p_ν
  double cdf(double t) const;
  // F⁻¹(r) = min{t : F(t) ≥ r}, r in [0, 1]; r ≤ 0 gives the smallest diameter with p > 0.
  double quantile(double r) const;
  // τ: the largest diameter with p > 0
  double largest() const;
  // p(τ): probability of the largest class
  double largest_probability() const;
};

// Builds a distribution from (diameter, weight) pairs in any order: merges equal diameters,
// drops zero weights, normalises. Throws std::invalid_argument on negative, non-finite or
// all-zero weights, weights whose sum overflows, and non-positive or non-finite diameters.
NumberDistribution make_number_distribution(std::vector<double> diameters, std::vector<double> weights);

}  // namespace resos
