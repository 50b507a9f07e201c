#pragma once
// The sample of one fraction (docs/method.md §3): N diameters by systematic sampling over the
// fraction's cdf range (F(t_{i−1}), F(ρ_i·t_i)], split into active spheres (z_j ≤ t_i) and
// boundary spheres (larger ones that shape the space the active ones fill).
#include <cstddef>
#include <cstdint>
#include <vector>

#include "resos/number_distribution.hpp"
#include "resos/setup.hpp"

namespace resos {

struct FractionSample {
  std::vector<double> diameter;       // z_0 ≤ … ≤ z_{N−1}
  std::vector<std::uint8_t> active;   // 1: z_j ≤ t_i (active), 0: boundary sphere
  std::size_t active_count = 0;       // L_i
  double v_active = 0;                // V_act = π/6 Σ_{active} d³
  double v_boundary = 0;              // V_bnd = π/6 Σ_{boundary} d³
  double offset = 0;                  // u in (0, 1]: ξ_i = F(t_{i−1}) + u·ε_i
  std::size_t boundary_count() const { return diameter.size() - active_count; }
};

// u in (0, 1] fixed by (seed, repetition, fraction), so a resumed run draws the same sample.
double sampling_offset(std::uint64_t seed, int repetition, int fraction);
// A packing seed fixed by (seed, repetition, fraction), independent of the sampling offset.
std::uint64_t packing_seed(std::uint64_t seed, int repetition, int fraction);

// Systematic sample of fraction `f` with offset u: z_j = F⁻¹(ξ + j·ε), ε = (F(ρ_i t_i) − F(t_{i−1}))/N.
// Evaluated in the fraction's own cdf coordinates (its classes renormalised, r_j = (u + j)/N),
// which is the same sample without losing the coarse fractions' shares (~1e-14) to rounding at 1.
// Throws std::invalid_argument for an empty fraction or a sample without active spheres.
FractionSample make_fraction_sample(const NumberDistribution& psd, const FractionSetup& f, std::size_t n, double u);

}  // namespace resos
