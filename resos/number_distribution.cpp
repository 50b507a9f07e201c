#include "resos/number_distribution.hpp"

#include <algorithm>
#include <cstdio>
#include <cmath>
#include <numeric>
#include <stdexcept>
#include <string>

namespace resos {

namespace {

std::string str(double x) {
  char b[32];
  std::snprintf(b, sizeof b, "%.10g", x);
  return b;
}

}  // namespace

double NumberDistribution::cdf(double t) const {
  // cumulative sum up to the last class with s_ν ≤ t
  double f = 0.0;
  for (std::size_t v = 0; v < diameter.size() && diameter[v] <= t; ++v) f += probability[v];
  return std::min(f, 1.0);
}

double NumberDistribution::quantile(double r) const {
  // Smallest s_ν whose cumulative sum reaches r. A relative slack of 1e-12 keeps
  // F⁻¹(F(t)) = t despite rounding of the partial sums.
  double f = 0.0;
  for (std::size_t v = 0; v < diameter.size(); ++v) {
    if (probability[v] <= 0.0) continue;
    f += probability[v];
    if (f >= r - 1e-12 * std::max(1.0, std::abs(r))) return diameter[v];
  }
  return largest();
}

double NumberDistribution::largest() const {
  for (std::size_t v = diameter.size(); v-- > 0;)
    if (probability[v] > 0.0) return diameter[v];
  throw std::logic_error("empty number distribution");
}

double NumberDistribution::largest_probability() const {
  for (std::size_t v = diameter.size(); v-- > 0;)
    if (probability[v] > 0.0) return probability[v];
  throw std::logic_error("empty number distribution");
}

NumberDistribution make_number_distribution(std::vector<double> diameters, std::vector<double> weights) {
  if (diameters.size() != weights.size())
    throw std::invalid_argument("number distribution: diameters and weights differ in length");
  std::vector<std::size_t> order(diameters.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  for (std::size_t k = 0; k < diameters.size(); ++k) {
    if (!std::isfinite(diameters[k]) || diameters[k] <= 0.0)
      throw std::invalid_argument("number distribution: diameter " + str(diameters[k]) + " is not a positive finite number");
    if (!std::isfinite(weights[k]) || weights[k] < 0.0)
      throw std::invalid_argument("number distribution: weight " + str(weights[k]) + " is negative or not finite");
  }
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return diameters[a] < diameters[b]; });
  NumberDistribution out;
  double total = 0.0;
  for (std::size_t k : order) {
    if (weights[k] == 0.0) continue;
    if (!out.diameter.empty() && out.diameter.back() == diameters[k]) {
      out.probability.back() += weights[k];
    } else {
      out.diameter.push_back(diameters[k]);
      out.probability.push_back(weights[k]);
    }
    total += weights[k];
  }
  if (!(total > 0.0)) throw std::invalid_argument("number distribution: all weights are zero");
  if (!std::isfinite(total)) throw std::invalid_argument("number distribution: the weights sum to more than a double holds");
  // A class whose share of the total is below the smallest double (a law's far tail: an RRSB
  // cumulative at 1 to the last bit, a tiny share over d³ at 10^4 classes per decade) would
  // keep a number share of 0: it holds no sphere of any sample, and is dropped.
  std::size_t kept = 0;
  for (std::size_t k = 0; k < out.probability.size(); ++k) {
    const double p = out.probability[k] / total;
    if (!(p > 0.0)) continue;
    out.diameter[kept] = out.diameter[k];
    out.probability[kept++] = p;
  }
  out.diameter.resize(kept);
  out.probability.resize(kept);
  return out;
}

}  // namespace resos
