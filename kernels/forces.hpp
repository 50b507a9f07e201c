#pragma once
// Overlap forces over the Verlet half list (each pair computed once). Threads own static sphere
// ranges balanced by pair count and accumulate into private force buffers, reduced in thread
// order afterwards: race-free and bit-reproducible for a given thread count (OpenMM's scheme).
#include <algorithm>
#include <cmath>
#include <vector>

#include "kernels/neighbour_list.hpp"
#include "kernels/sphere_state.hpp"

namespace resos::kernels {

struct ForceSums {
  double energy = 0;          // U = Σ_pairs (1 − r/σ)²
  double max_overlap = 0;     // max_pairs (1 − r/σ)
  double pair_force2 = 0;     // Σ_pairs |f_ij|², scale of the forces for the jamming test
};

// The overlap law of one pair (i, j) (DESIGN §9), from d = x_i − x_j wrapped to the minimum
// image and σ = R_i + R_j: with δ = max(0, 1 − r/σ) the relative overlap, U_ij = δ²,
// F_i = 2δ/(σ r)·d = −F_j, and the pair's contact stiffness 2/σ². Written once for the CPU and
// device kernels. (An overlap measured on the smaller sphere, h/(2 min R), was tried: it made
// small spheres wedged between large ones so stiff that they held the large ones apart — a
// log-uniform PSD of size ratio 100 jammed at 0.60 against 0.66 with this law; see
// docs/engine.md.)
struct PairForce {
  double fx, fy, fz;  // force on i
  double stiffness;   // 2/σ² in contact, else 0
  double delta;       // relative overlap δ = 1 − r/σ (0 if apart)
  double f;           // |F| = 2δ/σ
};

inline PairForce overlap_pair(double dx, double dy, double dz, double sigma) {
  dx -= std::floor(dx + 0.5);  // minimum image in the unit cube
  dy -= std::floor(dy + 0.5);
  dz -= std::floor(dz + 0.5);
  const double r = std::sqrt(dx * dx + dy * dy + dz * dz);
  const double delta = std::max(0.0, sigma - r) / sigma;
  const double f = 2.0 * delta / sigma;
  const double c = r > 0.0 ? f / r : 0.0;
  return {c * dx, c * dy, c * dz, delta > 0.0 ? 2.0 / (sigma * sigma) : 0.0, delta, f};
}

class ForceField {
 public:
  // Computes F into fx, fy, fz (resized to N) and returns the sums.
  ForceSums compute(const SphereState& s, const NeighbourList& list, int threads);
  const std::vector<double>& fx() const { return fx_; }
  const std::vector<double>& fy() const { return fy_; }
  const std::vector<double>& fz() const { return fz_; }
  // Σ_contacts 2/σ_ij²: the diagonal of the overlap energy's Hessian, FIRE's preconditioner.
  const std::vector<double>& stiffness() const { return km_; }

 private:
  std::vector<double> fx_, fy_, fz_, km_;
  std::vector<std::vector<double>> bx_, by_, bz_, bm_;  // per-thread buffers (thread 0 writes fx_ directly)
};

}  // namespace resos::kernels
