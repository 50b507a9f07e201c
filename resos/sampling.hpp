#pragma once
// Systematic sampling (docs/method.md §3): N diameters at equally spaced quantiles of a cdf range.
#include <cstddef>
#include <vector>

#include "resos/number_distribution.hpp"

namespace resos {

// Systematic sample over the cdf range (f_lo, f_hi]: ε = (f_hi − f_lo)/N,
// ξ = f_lo + u·ε with u in (0, 1], z_j = F⁻¹(ξ + j·ε), j = 0..N−1 (ascending).
std::vector<double> systematic_sample(const NumberDistribution& psd, double f_lo, double f_hi, std::size_t n, double u);

}  // namespace resos
