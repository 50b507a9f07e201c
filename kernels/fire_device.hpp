#pragma once
// Device variants of the FIRE minimiser's passes (fire.cpp), over arrays resident on the
// device (DeviceResidency, DeviceForceField). Each pass is a target region; only the scalar
// sums come back to the host, which keeps FIRE's control logic (one code path in fire.cpp).
#include <cstddef>
#include <vector>

#include "kernels/forces_device.hpp"
#include "kernels/neighbour_list.hpp"
#include "kernels/sphere_state.hpp"

namespace resos::kernels {

// Pass 1 sums: P = a·v, |v|², |a|², |F|² with a_i = F_i / m_i.
struct FirePower {
  double P = 0, vv = 0, aa = 0, ff = 0;
};

// Coefficients of pass 2 (fire.cpp): retreat x −= back·v, v ← keep·v, then
// v ← c1·(v + dt·a) + mix·a, x ← x + dt·v.
struct FireMove {
  double dt, back, keep, c1, mix;
};

// Pass 2 for sphere i, the same for the CPU loop (fire.cpp) and the device kernel: returns its
// squared displacement since the list build. A sphere without contacts (km = 0) stops: no force
// to follow, and a rattler in flight would only force list rebuilds. The arrays come one by one:
// on the device they are the target region's translated pointers.
inline double fire_move_sphere(std::size_t i, const FireMove& m, const double* fx, const double* fy, const double* fz,
                               const double* km, double* px, double* py, double* pz, double* pvx, double* pvy,
                               double* pvz, const float* xr, const float* yr, const float* zr) {
  const double im = km[i] > 0.0 ? 1.0 / km[i] : 0.0;
  const double ax = fx[i] * im, ay = fy[i] * im, az = fz[i] * im;
  const double k_i = km[i] > 0.0 ? m.keep : 0.0;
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

// Pass 1 as `f.chunks()` contiguous index ranges, each summed like one CPU thread's range,
// combined in range order: the same bits as the CPU pass with that many threads, and the
// same bits on every run on a GPU.
FirePower fire_power_device(const SphereState& s, DeviceForceField& f);

// Pass 2; level_disp[q] ← the largest displacement in level q since the list build.
void fire_move_device(SphereState& s, const std::vector<GridLevel>& levels, DeviceForceField& f, const FireMove& m,
                      std::vector<double>& level_disp);

// Largest displacement per level since the list build, without moving.
void displacement_device(const SphereState& s, const std::vector<GridLevel>& levels, DeviceForceField& f,
                         std::vector<double>& level_disp);

void zero_velocities_device(SphereState& s, int device, bool parallel);

}  // namespace resos::kernels
