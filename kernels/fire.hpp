#pragma once
// FIRE 2.0 minimiser (Bitzek et al. 2006; Guénolé et al. 2020, semi-implicit Euler variant) of
// the overlap energy, preconditioned per sphere: a_i = F_i / m_i with m_i the diagonal
// stiffness Σ_contacts 2w_ij/σ_ij² (Jacobi), so a small sphere in a crowd, a small sphere caught in
// a large one and a large sphere with thousands of small contacts relax at the same pace. Stops at the first valid state
// (max relative overlap ≤ tolerance) or when the state is jammed: forces balanced,
// |ΣF| ≪ |pair forces|, with overlaps left.
#include <functional>
#include <vector>

#include "kernels/forces.hpp"
#include "kernels/forces_device.hpp"
#include "kernels/neighbour_list.hpp"
#include "kernels/sphere_state.hpp"

namespace resos::kernels {

struct FireParameters {
  double dt_start = 0.1, dt_max = 1.0, dt_min = 0.002;
  int n_delay = 20;
  double f_inc = 1.1, f_dec = 0.5, alpha_start = 0.25, f_alpha = 0.99;
  double jam_ratio = 1e-3;      // jammed when sqrt(Σ|F_i|² / Σ|f_ij|²) falls below this
  long stall_window = 2000;     // ... or when U fell by less than 1 % over this many steps
};

enum class RelaxOutcome { valid, jammed, step_limit };

struct RelaxResult {
  RelaxOutcome outcome = RelaxOutcome::step_limit;
  long steps = 0;
  ForceSums sums;
};

class FireMinimiser {
 public:
  FireMinimiser(FireParameters parameters, int threads) : p_(parameters), threads_(threads) {}

  // Relaxes at fixed scale. `tick` is called every few dozen steps with the current sums.
  // `jam_ratio` overrides the parameters' (0: keep). `control`, if given, is called after each
  // force evaluation: it may change s.scale (growth) and returns false to stop (outcome valid).
  RelaxResult relax(SphereState& s, std::vector<GridLevel>& levels, NeighbourList& list, ForceField& forces,
                    double overlap_tolerance, long max_steps, const std::function<void(const ForceSums&, long)>& tick,
                    double jam_ratio = 0.0, const std::function<bool(const ForceSums&, long)>& control = {});

  // From now on relax runs its passes on the device (fire_device.hpp) with `device`'s arrays
  // and ignores `forces`; the sphere arrays must be resident (DeviceResidency). The host keeps
  // the control logic and the list build; positions come back at each build and at the end
  // of each relax. nullptr: back to the CPU kernels.
  void run_on_device(DeviceForceField* device) { device_ = device; }

 private:
  FireParameters p_;
  int threads_;
  DeviceForceField* device_ = nullptr;
  std::vector<double> disp_;  // per level, per thread scratch
};

}  // namespace resos::kernels
