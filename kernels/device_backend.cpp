#include "kernels/device_backend.hpp"

#include <omp.h>

#include <algorithm>
#include <cmath>

#include "kernels/parallel.hpp"

namespace resos::kernels {

namespace {

int chunks_for(const SphereState& s, const DevicePlan& plan, int threads) {
  return plan.initial_device ? threads : static_cast<int>(std::max<std::size_t>(1, s.size() / 64));
}

}  // namespace

DeviceBackend::DeviceBackend(SphereState& s, const DevicePlan& plan, int threads)
    : resident_(s, plan.device_number),
      forces_(plan.device_number, s.size(), chunks_for(s, plan, threads), !plan.initial_device) {}

void DeviceBackend::before_list_build(SphereState& s) {
  forces_.release_list();
  positions_to_host(s);
}

FirePower DeviceBackend::power(const SphereState& s, const NeighbourList&) {
  const std::size_t n = s.size();
  const ForceRecord* f = forces_.records();
  const double *vx = s.vx.data(), *vy = s.vy.data(), *vz = s.vz.data();
  double* part = forces_.partial();
  const int chunks = forces_.chunks();
  const int device = forces_.device();
  const bool threaded = forces_.parallel();
#pragma omp target teams distribute parallel for device(device) if (parallel : threaded)
  for (int c = 0; c < chunks; ++c) {
    const IndexRange r = static_range(n, c, chunks);
    const FirePower p = fire_power_range(r.begin, r.end, f, vx, vy, vz);
    double* out = part + 4 * c;
    out[0] = p.P; out[1] = p.vv; out[2] = p.aa; out[3] = p.ff;
  }
  // Ordered combination in two levels: groups of 64 ranges in parallel, then the groups.
  constexpr int group = 64;
  const int groups = (chunks + group - 1) / group;
#pragma omp target teams distribute parallel for device(device) if (parallel : threaded)
  for (int g = 0; g < groups; ++g) {
    double sum[4] = {0, 0, 0, 0};
    const int end = std::min(chunks, (g + 1) * group);
    for (int c = g * group; c < end; ++c)
      for (int q = 0; q < 4; ++q) sum[q] += part[4 * c + q];
    for (int q = 0; q < 4; ++q) part[4 * g * group + q] = sum[q];
  }
  double P = 0, vv = 0, aa = 0, ff = 0;
#pragma omp target device(device) map(tofrom : P, vv, aa, ff)
  for (int g = 0; g < groups; ++g) {
    P += part[4 * g * group];
    vv += part[4 * g * group + 1];
    aa += part[4 * g * group + 2];
    ff += part[4 * g * group + 3];
  }
  return {P, vv, aa, ff};
}

void DeviceBackend::move(SphereState& s, const std::vector<GridLevel>& levels, const NeighbourList&, const FireMove& mv,
                         std::vector<double>& level_disp) {
  const ForceRecord* f = forces_.records();
  const float *xr = forces_.x_ref(), *yr = forces_.y_ref(), *zr = forces_.z_ref();
  double *px = s.x.data(), *py = s.y.data(), *pz = s.z.data();
  double *pvx = s.vx.data(), *pvy = s.vy.data(), *pvz = s.vz.data();
  const double dt = mv.dt, back = mv.back, keep = mv.keep, c1 = mv.c1, mix = mv.mix;
  const int device = forces_.device();
  const bool threaded = forces_.parallel();
  for (std::size_t q = 0; q < levels.size(); ++q) {
    const std::size_t b = levels[q].begin, e = levels[q].end;
    double m = 0;
#pragma omp target teams distribute parallel for device(device) if (parallel : threaded) reduction(max : m)
    for (std::size_t i = b; i < e; ++i) {
      const FireMove step{dt, back, keep, c1, mix};
      m = std::max(m, fire_move_sphere(i, step, f, px, py, pz, pvx, pvy, pvz, xr, yr, zr));
    }
    level_disp[q] = std::sqrt(m);
  }
}

void DeviceBackend::displacement(const SphereState& s, const std::vector<GridLevel>& levels, const NeighbourList&,
                                 std::vector<double>& level_disp) {
  const float *xr = forces_.x_ref(), *yr = forces_.y_ref(), *zr = forces_.z_ref();
  const double *px = s.x.data(), *py = s.y.data(), *pz = s.z.data();
  const int device = forces_.device();
  const bool threaded = forces_.parallel();
  for (std::size_t q = 0; q < levels.size(); ++q) {
    const std::size_t b = levels[q].begin, e = levels[q].end;
    double m = 0;
#pragma omp target teams distribute parallel for device(device) if (parallel : threaded) reduction(max : m)
    for (std::size_t i = b; i < e; ++i) m = std::max(m, displacement2_sphere(i, px, py, pz, xr, yr, zr));
    level_disp[q] = std::sqrt(m);
  }
}

void DeviceBackend::rest(SphereState& s) {
  double *vx = s.vx.data(), *vy = s.vy.data(), *vz = s.vz.data();
  const std::size_t n = s.size();
  const int device = forces_.device();
  const bool threaded = forces_.parallel();
#pragma omp target teams distribute parallel for device(device) if (parallel : threaded)
  for (std::size_t i = 0; i < n; ++i) rest_sphere(i, vx, vy, vz);
}

}  // namespace resos::kernels
