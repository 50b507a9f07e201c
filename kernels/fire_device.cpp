#include "kernels/fire_device.hpp"

#include <omp.h>

#include <algorithm>
#include <cmath>

#include "kernels/parallel.hpp"

namespace resos::kernels {

FirePower fire_power_device(const SphereState& s, DeviceForceField& f) {
  const std::size_t n = s.size();
  const double *fx = f.fx(), *fy = f.fy(), *fz = f.fz(), *km = f.stiffness();
  const double *vx = s.vx.data(), *vy = s.vy.data(), *vz = s.vz.data();
  double* part = f.partial();
  const int chunks = f.chunks();
#pragma omp target teams distribute parallel for device(f.device()) if (parallel : f.parallel())
  for (int c = 0; c < chunks; ++c) {
    const IndexRange r = static_range(n, c, chunks);
    double P = 0, vv = 0, aa = 0, ff = 0;
#pragma omp simd reduction(+ : P, vv, aa, ff)
    for (std::size_t i = r.begin; i < r.end; ++i) {
      const double im = km[i] > 0.0 ? 1.0 / km[i] : 0.0;
      const double ax = fx[i] * im, ay = fy[i] * im, az = fz[i] * im;
      P += ax * vx[i] + ay * vy[i] + az * vz[i];
      vv += vx[i] * vx[i] + vy[i] * vy[i] + vz[i] * vz[i];
      aa += ax * ax + ay * ay + az * az;
      ff += fx[i] * fx[i] + fy[i] * fy[i] + fz[i] * fz[i];
    }
    double* out = part + 4 * c;
    out[0] = P; out[1] = vv; out[2] = aa; out[3] = ff;
  }
  // Ordered combination in two levels: groups of 64 ranges in parallel, then the groups.
  constexpr int group = 64;
  const int groups = (chunks + group - 1) / group;
#pragma omp target teams distribute parallel for device(f.device()) if (parallel : f.parallel())
  for (int g = 0; g < groups; ++g) {
    double sum[4] = {0, 0, 0, 0};
    const int end = std::min(chunks, (g + 1) * group);
    for (int c = g * group; c < end; ++c)
      for (int q = 0; q < 4; ++q) sum[q] += part[4 * c + q];
    for (int q = 0; q < 4; ++q) part[4 * g * group + q] = sum[q];
  }
  double P = 0, vv = 0, aa = 0, ff = 0;
#pragma omp target device(f.device()) map(tofrom : P, vv, aa, ff)
  for (int g = 0; g < groups; ++g) {
    P += part[4 * g * group];
    vv += part[4 * g * group + 1];
    aa += part[4 * g * group + 2];
    ff += part[4 * g * group + 3];
  }
  return {P, vv, aa, ff};
}

void fire_move_device(SphereState& s, const std::vector<GridLevel>& levels, DeviceForceField& f, const FireMove& mv,
                      std::vector<double>& level_disp) {
  const double *fx = f.fx(), *fy = f.fy(), *fz = f.fz(), *km = f.stiffness();
  const float *xr = f.x_ref(), *yr = f.y_ref(), *zr = f.z_ref();
  double *px = s.x.data(), *py = s.y.data(), *pz = s.z.data();
  double *pvx = s.vx.data(), *pvy = s.vy.data(), *pvz = s.vz.data();
  const double dt = mv.dt, back = mv.back, keep = mv.keep, c1 = mv.c1, mix = mv.mix;
  for (std::size_t q = 0; q < levels.size(); ++q) {
    const std::size_t b = levels[q].begin, e = levels[q].end;
    double m = 0;
#pragma omp target teams distribute parallel for device(f.device()) if (parallel : f.parallel()) reduction(max : m)
    for (std::size_t i = b; i < e; ++i) {
      const FireMove step{dt, back, keep, c1, mix};
      m = std::max(m, fire_move_sphere(i, step, fx, fy, fz, km, px, py, pz, pvx, pvy, pvz, xr, yr, zr));
    }
    level_disp[q] = std::sqrt(m);
  }
}

void displacement_device(const SphereState& s, const std::vector<GridLevel>& levels, DeviceForceField& f,
                         std::vector<double>& level_disp) {
  const float *xr = f.x_ref(), *yr = f.y_ref(), *zr = f.z_ref();
  const double *px = s.x.data(), *py = s.y.data(), *pz = s.z.data();
  for (std::size_t q = 0; q < levels.size(); ++q) {
    const std::size_t b = levels[q].begin, e = levels[q].end;
    double m = 0;
#pragma omp target teams distribute parallel for device(f.device()) if (parallel : f.parallel()) reduction(max : m)
    for (std::size_t i = b; i < e; ++i) {
      const double dx = min_image(px[i] - xr[i]), dy = min_image(py[i] - yr[i]), dz = min_image(pz[i] - zr[i]);
      m = std::max(m, dx * dx + dy * dy + dz * dz);
    }
    level_disp[q] = std::sqrt(m);
  }
}

void zero_velocities_device(SphereState& s, int device, bool parallel) {
  double *vx = s.vx.data(), *vy = s.vy.data(), *vz = s.vz.data();
  const std::size_t n = s.size();
#pragma omp target teams distribute parallel for device(device) if (parallel : parallel)
  for (std::size_t i = 0; i < n; ++i) vx[i] = vy[i] = vz[i] = 0.0;
}

}  // namespace resos::kernels
