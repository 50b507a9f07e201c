#include "kernels/fire.hpp"

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "kernels/fire_device.hpp"
#include "kernels/packing_device.hpp"
#include "kernels/parallel.hpp"

namespace resos::kernels {

namespace {

// level_disp[q] = sqrt(max over threads of their squared displacement in level q).
void combine_level_max(const std::vector<double>& thread_disp, int threads, std::vector<double>& level_disp) {
  const std::size_t nl = level_disp.size();
  for (std::size_t q = 0; q < nl; ++q) {
    double m = 0;
    for (int t = 0; t < threads; ++t) m = std::max(m, thread_disp[static_cast<std::size_t>(t) * nl + q]);
    level_disp[q] = std::sqrt(m);
  }
}

}  // namespace

RelaxResult FireMinimiser::relax(SphereState& s, std::vector<GridLevel>& levels, NeighbourList& list, ForceField& forces,
                                 double overlap_tolerance, long max_steps,
                                 const std::function<void(const ForceSums&, long)>& tick, double jam_ratio,
                                 const std::function<bool(const ForceSums&, long)>& control) {
  if (jam_ratio <= 0.0) jam_ratio = p_.jam_ratio;
  const std::size_t n = s.size();
  const int T = threads_;
  const std::size_t nl = levels.size();
  DeviceForceField* const dev = device_;
  // Device: the host may have moved, reordered or restored spheres since the last relax.
  struct BackToHost {
    DeviceForceField* dev;
    SphereState& s;
    ~BackToHost() {
      if (dev) positions_to_host(s, dev->device());
    }
  } back_to_host{dev, s};
  if (dev) {
    state_to_device(s, dev->device());
    zero_velocities_device(s, dev->device(), dev->parallel());
  } else {
    std::fill(s.vx.begin(), s.vx.end(), 0.0);
    std::fill(s.vy.begin(), s.vy.end(), 0.0);
    std::fill(s.vz.begin(), s.vz.end(), 0.0);
  }

  // Level of each thread's range boundaries: levels are contiguous index ranges.
  std::vector<double> level_disp(nl, 0.0);
  std::vector<double> thread_disp(static_cast<std::size_t>(T) * nl, 0.0);
  std::vector<double> red(static_cast<std::size_t>(T) * 4, 0.0);

  bool rebuild = !list.built_for(n) || list.needs_rebuild(level_disp, s.scale, levels);
  // Displacements since the last build must be measured, not assumed zero.
  auto measure = [&]() {
    const auto &xr = list.x_ref(), &yr = list.y_ref(), &zr = list.z_ref();
#pragma omp parallel num_threads(T)
    {
      const int t = omp_get_thread_num();
      const IndexRange r = static_range(n, t, T);
      for (std::size_t q = 0; q < nl; ++q) {
        const std::size_t b = std::max(r.begin, levels[q].begin), e = std::min(r.end, levels[q].end);
        double m = 0;
#pragma omp simd reduction(max : m)
        for (std::size_t i = b; i < e; ++i) {
          const double dx = min_image(s.x[i] - xr[i]), dy = min_image(s.y[i] - yr[i]), dz = min_image(s.z[i] - zr[i]);
          m = std::max(m, dx * dx + dy * dy + dz * dz);
        }
        thread_disp[static_cast<std::size_t>(t) * nl + q] = m;
      }
    }
    combine_level_max(thread_disp, T, level_disp);
  };
  // The list is built on the host; the device gets a copy after each build.
  auto build = [&]() {
    if (dev) {
      dev->release_list();
      positions_to_host(s, dev->device());
    }
    list.build(s, levels, T);
    if (dev) dev->upload_list(list);
    std::fill(level_disp.begin(), level_disp.end(), 0.0);
  };
  if (dev && !dev->has_list()) rebuild = true;
  if (!rebuild) {
    if (dev) displacement_device(s, levels, *dev, level_disp);
    else measure();
    rebuild = list.needs_rebuild(level_disp, s.scale, levels);
  }
  if (rebuild) build();

  double dt = p_.dt_start, alpha = p_.alpha_start;
  long n_pos = 0;
  RelaxResult result;
  double stall_energy = -1.0;
  for (long step = 0;; ++step) {
    const ForceSums sums = dev ? dev->compute(s) : forces.compute(s, list, T);
    result.sums = sums;
    result.steps = step;
    if (!std::isfinite(sums.energy)) throw std::runtime_error("packing engine: non-finite overlap energy");
    if (control) {
      if (!control(sums, step)) {
        result.outcome = RelaxOutcome::valid;
        return result;
      }
    } else if (sums.max_overlap <= overlap_tolerance) {
      result.outcome = RelaxOutcome::valid;
      return result;
    }
    if (step >= max_steps) {
      result.outcome = RelaxOutcome::step_limit;
      return result;
    }
    const double* fx = forces.fx().data();
    const double* fy = forces.fy().data();
    const double* fz = forces.fz().data();
    // a_i = F_i / m_i with m_i the contact stiffness Σ 2w/σ² (Jacobi); no contact, no push.
    const double* km = forces.stiffness().data();
    // Pass 1: P = a·v, |v|², |a|², |F|².
    double P = 0, vv = 0, aa = 0, ff = 0;
    if (dev) {
      const FirePower power = fire_power_device(s, *dev);
      P = power.P; vv = power.vv; aa = power.aa; ff = power.ff;
    } else {
#pragma omp parallel num_threads(T)
    {
      const int t = omp_get_thread_num();
      const IndexRange r = static_range(n, t, T);
      double P = 0, vv = 0, aa = 0, ff = 0;
#pragma omp simd reduction(+ : P, vv, aa, ff)
      for (std::size_t i = r.begin; i < r.end; ++i) {
        const double im = km[i] > 0.0 ? 1.0 / km[i] : 0.0;
        const double ax = fx[i] * im, ay = fy[i] * im, az = fz[i] * im;
        P += ax * s.vx[i] + ay * s.vy[i] + az * s.vz[i];
        vv += s.vx[i] * s.vx[i] + s.vy[i] * s.vy[i] + s.vz[i] * s.vz[i];
        aa += ax * ax + ay * ay + az * az;
        ff += fx[i] * fx[i] + fy[i] * fy[i] + fz[i] * fz[i];
      }
      double* out = &red[static_cast<std::size_t>(t) * 4];
      out[0] = P; out[1] = vv; out[2] = aa; out[3] = ff;
    }
    for (int t = 0; t < T; ++t) {
      P += red[static_cast<std::size_t>(t) * 4];
      vv += red[static_cast<std::size_t>(t) * 4 + 1];
      aa += red[static_cast<std::size_t>(t) * 4 + 2];
      ff += red[static_cast<std::size_t>(t) * 4 + 3];
    }
    }
    // Jammed: forces balance while overlaps remain.
    if (!control && step > p_.n_delay && ff < jam_ratio * jam_ratio * sums.pair_force2) {
      result.outcome = RelaxOutcome::jammed;
      return result;
    }
    if (!control && step % p_.stall_window == 0) {
      if (stall_energy > 0 && sums.energy > 0.99 * stall_energy) {
        result.outcome = RelaxOutcome::jammed;
        return result;
      }
      stall_energy = sums.energy;
    }
    if (tick && step % 64 == 0) tick(sums, step);

    double back = 0.0;  // x -= back·v before the velocity step (FIRE's retreat on P ≤ 0)
    if (P > 0) {
      if (++n_pos > p_.n_delay) {
        dt = std::min(dt * p_.f_inc, p_.dt_max);
        alpha *= p_.f_alpha;
      }
    } else {
      n_pos = 0;
      if (step >= p_.n_delay) dt = std::max(dt * p_.f_dec, p_.dt_min);
      alpha = p_.alpha_start;
      back = 0.5 * dt;
      vv = 0.0;
    }
    const double keep = P > 0 ? 1.0 : 0.0;  // v ← 0 on retreat
    // |v + dt·a| after the velocity step, for the mixing v ← (1−α)v + α|v| â.
    const double vnew = std::sqrt(std::max(0.0, keep * (vv + 2 * dt * P) + dt * dt * aa));
    const double mix = aa > 0 ? alpha * vnew / std::sqrt(aa) : 0.0;
    const double c1 = 1.0 - alpha;
    const auto &xr = list.x_ref(), &yr = list.y_ref(), &zr = list.z_ref();
    // Pass 2: velocity step, mixing, position step, wrap, displacement since the list build.
    if (dev) {
      fire_move_device(s, levels, *dev, {dt, back, keep, c1, mix}, level_disp);
    } else {
#pragma omp parallel num_threads(T)
    {
      const int t = omp_get_thread_num();
      const IndexRange r = static_range(n, t, T);
      const FireMove step{dt, back, keep, c1, mix};
      double *px = s.x.data(), *py = s.y.data(), *pz = s.z.data(), *pvx = s.vx.data(), *pvy = s.vy.data(), *pvz = s.vz.data();
      for (std::size_t q = 0; q < nl; ++q) {
        const std::size_t b = std::max(r.begin, levels[q].begin), e = std::min(r.end, levels[q].end);
        double m = 0;
#pragma omp simd reduction(max : m)
        for (std::size_t i = b; i < e; ++i)
          m = std::max(m, fire_move_sphere(i, step, fx, fy, fz, km, px, py, pz, pvx, pvy, pvz, xr.data(), yr.data(), zr.data()));
        thread_disp[static_cast<std::size_t>(t) * nl + q] = m;
      }
    }
    combine_level_max(thread_disp, T, level_disp);
    }
    if (list.needs_rebuild(level_disp, s.scale, levels)) build();
  }
}

}  // namespace resos::kernels
