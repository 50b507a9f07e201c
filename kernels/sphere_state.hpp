#pragma once
// Structure-of-arrays state of a packing in progress. The engine works in a unit periodic cube
// (L = 1) with radii R_i = scale · r_i, r_i the caller's radii: compressing the packing is a
// change of one number, positions stay put. Spheres are stored ordered by grid level and then
// by cell, so that each level is a contiguous index range; `id` maps back to the caller's order.
#include <cstdint>
#include <vector>

namespace resos::kernels {

struct SphereState {
  std::vector<double> x, y, z;        // centres in [0, 1)
  std::vector<double> vx, vy, vz;     // minimiser velocities
  std::vector<double> radius;         // caller's radius r_i (unscaled)
  std::vector<std::int32_t> id;       // index in the caller's order
  double scale = 1.0;                 // R_i = scale · r_i
  // Reference radius r_c of the weighted contact law (caller's unit; forces.hpp, pair_weight):
  // two spheres of this radius have weight 1. 0: every pair has weight 1 (the plain law).
  double contact_radius = 0.0;

  std::size_t size() const { return x.size(); }
  void resize(std::size_t n) {
    for (auto* a : {&x, &y, &z, &vx, &vy, &vz, &radius}) a->assign(n, 0.0);
    id.assign(n, 0);
  }
};

}  // namespace resos::kernels
