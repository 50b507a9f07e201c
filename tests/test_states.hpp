#pragma once
// Engine states for the kernel tests: spheres at uniform random positions in the unit cube.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "kernels/sphere_state.hpp"

namespace resos_test {

// Scale that gives packing density φ in the unit cube: φ = scale³ Σ 4/3 π r³.
inline double scale_for(const std::vector<double>& radius, double phi) {
  double v = 0;
  for (double r : radius) v += 4.0 / 3.0 * M_PI * r * r * r;
  return std::cbrt(phi / v);
}

// The caller's radii sorted ascending (as the engine stores them), uniform random positions.
inline resos::kernels::SphereState random_state(std::vector<double> radius, double scale, std::uint64_t seed) {
  std::sort(radius.begin(), radius.end());
  resos::kernels::SphereState s;
  s.resize(radius.size());
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (std::size_t i = 0; i < radius.size(); ++i) {
    s.x[i] = u(rng);
    s.y[i] = u(rng);
    s.z[i] = u(rng);
    s.radius[i] = radius[i];
    s.id[i] = static_cast<std::int32_t>(i);
  }
  s.scale = scale;
  return s;
}

// The same at packing density φ.
inline resos::kernels::SphereState random_state_at(const std::vector<double>& radius, double phi, std::uint64_t seed) {
  return random_state(radius, scale_for(radius, phi), seed);
}

// n radii log-uniform over `decades` decades below 1: r = 10^(−decades·u), u uniform in [0, 1).
inline std::vector<double> log_uniform_radii(std::size_t n, double decades, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<double> radius(n);
  for (double& r : radius) r = std::pow(10.0, -decades * u(rng));
  return radius;
}

}  // namespace resos_test
