#include "kernels/cpu_backend.hpp"

#include <omp.h>

#include <algorithm>
#include <cmath>

#include "kernels/parallel.hpp"

namespace resos::kernels {

// The list's ranges hold the thread's pairs' spheres, whose forces and records are in its
// core's cache. One thread takes [0, n) whole, the union of its ranges, summed in one pass (the
// bits from before the ranges).
std::span<const IndexRange> CpuBackend::spheres_of(const NeighbourList& list, std::size_t n, int t) {
  if (threads_ > 1 && list.built_for(n) && list.threads() == threads_) return list.ranges(t);
  IndexRange& r = fallback_[static_cast<std::size_t>(t)];
  r = static_range(n, t, threads_);
  return {&r, 1};
}

FirePower CpuBackend::power(const SphereState& s, const NeighbourList& list) {
  const std::size_t n = s.size();
  const int T = threads_;
  range_power_.resize(static_cast<std::size_t>(T));
  fallback_.resize(static_cast<std::size_t>(T));
  const ForceRecord* f = forces_.records().data();
  const double *vx = s.vx.data(), *vy = s.vy.data(), *vz = s.vz.data();
#pragma omp parallel num_threads(T)
  {
    const int t = omp_get_thread_num();
    FirePower sum;  // the thread's ranges in order
    for (const IndexRange& r : spheres_of(list, n, t)) sum += fire_power_range(r.begin, r.end, f, vx, vy, vz);
    range_power_[static_cast<std::size_t>(t)] = sum;
  }
  FirePower sum;
  for (const FirePower& p : range_power_) sum += p;
  return sum;
}

// The largest value of body(i) in each level, each thread over its spheres; the maximum does
// not depend on the order, so the ranges are combined as they come.
template <class Body>
void CpuBackend::level_max(const NeighbourList& list, std::size_t n, const std::vector<GridLevel>& levels, std::vector<double>& level_disp,
                           Body body) {
  const std::size_t nl = levels.size();
  const int T = threads_;
  range_disp_.assign(static_cast<std::size_t>(T) * nl, 0.0);
  fallback_.resize(static_cast<std::size_t>(T));
#pragma omp parallel num_threads(T)
  {
    const int t = omp_get_thread_num();
    const std::span<const IndexRange> mine = spheres_of(list, n, t);
    // A thread-local copy: the shared closure's pointers would be reloaded after every store
    // (they might alias), which keeps the loop from vectorising.
    const Body local_body = body;
    for (std::size_t q = 0; q < nl; ++q) {
      double m = 0;
      for (const IndexRange& r : mine) {
        const std::size_t b = std::max(r.begin, levels[q].begin), e = std::min(r.end, levels[q].end);
#pragma omp simd reduction(max : m)
        for (std::size_t i = b; i < e; ++i) m = std::max(m, local_body(i));
      }
      range_disp_[static_cast<std::size_t>(t) * nl + q] = m;
    }
  }
  combine_level_max(level_disp);
}

void CpuBackend::move(SphereState& s, const std::vector<GridLevel>& levels, const NeighbourList& list, const FireMove& step,
                      std::vector<double>& level_disp) {
  const ForceRecord* f = forces_.records().data();
  double *px = s.x.data(), *py = s.y.data(), *pz = s.z.data(), *pvx = s.vx.data(), *pvy = s.vy.data(), *pvz = s.vz.data();
  const float *xr = list.x_ref().data(), *yr = list.y_ref().data(), *zr = list.z_ref().data();
  level_max(list, s.size(), levels, level_disp, [=](std::size_t i) {
    return fire_move_sphere(i, step, f, px, py, pz, pvx, pvy, pvz, xr, yr, zr);
  });
}

void CpuBackend::displacement(const SphereState& s, const std::vector<GridLevel>& levels, const NeighbourList& list,
                              std::vector<double>& level_disp) {
  const double *px = s.x.data(), *py = s.y.data(), *pz = s.z.data();
  const float *xr = list.x_ref().data(), *yr = list.y_ref().data(), *zr = list.z_ref().data();
  level_max(list, s.size(), levels, level_disp, [=](std::size_t i) { return displacement2_sphere(i, px, py, pz, xr, yr, zr); });
}

void CpuBackend::rest(SphereState& s) {
  double *vx = s.vx.data(), *vy = s.vy.data(), *vz = s.vz.data();
  const std::size_t n = s.size();
  for (std::size_t i = 0; i < n; ++i) rest_sphere(i, vx, vy, vz);
}

void CpuBackend::combine_level_max(std::vector<double>& level_disp) const {
  const std::size_t nl = level_disp.size();
  for (std::size_t q = 0; q < nl; ++q) {
    double m = 0;
    for (int t = 0; t < threads_; ++t) m = std::max(m, range_disp_[static_cast<std::size_t>(t) * nl + q]);
    level_disp[q] = std::sqrt(m);
  }
}

}  // namespace resos::kernels
