#pragma once
// The per-sphere bodies of the minimiser's passes, written once: the CPU backend
// (cpu_backend.hpp) and the device backend (device_backend.hpp) only supply the loops around
// them. The arrays come one by one: on the device they are a target region's translated pointers.
#include <cstddef>

#include "kernels/forces.hpp"
#include "kernels/neighbour_list.hpp"

namespace resos::kernels {

// FIRE's power pass sums: P = a·v, |v|², |a|², |F|² with a_i = F_i / m_i.
struct FirePower {
  double P = 0, vv = 0, aa = 0, ff = 0;
  FirePower& operator+=(const FirePower& o) {
    P += o.P;
    vv += o.vv;
    aa += o.aa;
    ff += o.ff;
    return *this;
  }
};

// Coefficients of the move pass: retreat x −= back·v, v ← keep·v, then
// v ← c1·(v + dt·a) + mix·a, x ← x + dt·v.
struct FireMove {
  double dt, back, keep, c1, mix;
};

// Sphere i's terms of the power pass. m_i is the contact stiffness Σ 2w/σ² (Jacobi
// preconditioner); a sphere without contacts has no acceleration.
inline FirePower fire_power_sphere(std::size_t i, const ForceRecord* f, const double* vx, const double* vy, const double* vz) {
  const ForceRecord& g = f[i];
  const double im = g.km > 0.0 ? 1.0 / g.km : 0.0;
  const double ax = g.fx * im, ay = g.fy * im, az = g.fz * im;
  return {ax * vx[i] + ay * vy[i] + az * vz[i], vx[i] * vx[i] + vy[i] * vy[i] + vz[i] * vz[i], ax * ax + ay * ay + az * az,
          g.fx * g.fx + g.fy * g.fy + g.fz * g.fz};
}

// The power pass over [begin, end), summed in index order by lanes (one CPU thread's range,
// or one device chunk: the same bits for the same ranges).
inline FirePower fire_power_range(std::size_t begin, std::size_t end, const ForceRecord* f, const double* vx, const double* vy,
                                  const double* vz) {
  double P = 0, vv = 0, aa = 0, ff = 0;
#pragma omp simd reduction(+ : P, vv, aa, ff)
  for (std::size_t i = begin; i < end; ++i) {
    const FirePower p = fire_power_sphere(i, f, vx, vy, vz);
    P += p.P;
    vv += p.vv;
    aa += p.aa;
    ff += p.ff;
  }
  return {P, vv, aa, ff};
}

// The move pass for sphere i: velocity step, mixing, position step, wrap into [0, 1); returns
// the squared displacement since the list build. A sphere without contacts (km = 0) stops: no
// force to follow, and a rattler in flight would only force list rebuilds.
inline double fire_move_sphere(std::size_t i, const FireMove& m, const ForceRecord* f, double* px, double* py, double* pz,
                               double* pvx, double* pvy, double* pvz, const float* xr, const float* yr, const float* zr) {
  const ForceRecord& g = f[i];
  const double im = g.km > 0.0 ? 1.0 / g.km : 0.0;
  const double ax = g.fx * im, ay = g.fy * im, az = g.fz * im;
  const double k_i = g.km > 0.0 ? m.keep : 0.0;
  double vx = k_i * pvx[i], vy = k_i * pvy[i], vz = k_i * pvz[i];
  double x = px[i] - m.back * pvx[i], y = py[i] - m.back * pvy[i], z = pz[i] - m.back * pvz[i];
  vx = m.c1 * (vx + m.dt * ax) + m.mix * ax;
  vy = m.c1 * (vy + m.dt * ay) + m.mix * ay;
  vz = m.c1 * (vz + m.dt * az) + m.mix * az;
  x += m.dt * vx; y += m.dt * vy; z += m.dt * vz;
  x -= __builtin_floor(x); y -= __builtin_floor(y); z -= __builtin_floor(z);
  px[i] = x; py[i] = y; pz[i] = z;
  pvx[i] = vx; pvy[i] = vy; pvz[i] = vz;
  const double dx = min_image(x - xr[i]), dy = min_image(y - yr[i]), dz = min_image(z - zr[i]);
  return dx * dx + dy * dy + dz * dz;
}

// The velocity reset at the start of a relaxation.
inline void rest_sphere(std::size_t i, double* vx, double* vy, double* vz) { vx[i] = vy[i] = vz[i] = 0.0; }

}  // namespace resos::kernels
