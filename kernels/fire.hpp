#pragma once
// FIRE 2.0 minimiser (Bitzek et al. 2006; Guénolé et al. 2020, semi-implicit Euler variant) of
// the overlap energy on an Engine, preconditioned per sphere: a_i = F_i / m_i with m_i the
// diagonal stiffness Σ_contacts 2w_ij/σ_ij² (Jacobi), so a small sphere in a crowd, a small
// sphere caught in a large one and a large sphere with thousands of small contacts relax at
// the same pace. One step (FireMinimiser::step): forces, power pass, FIRE's dt/α update, move
// pass, list check. A relaxation stops at the first valid state (max relative overlap ≤
// tolerance) or when the state is jammed: forces balanced, |ΣF| ≪ |pair forces|, overlaps left.
#include <cmath>
#include <stdexcept>

#include "kernels/engine.hpp"
#include "kernels/fire_kernels.hpp"
#include "kernels/forces.hpp"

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

// What ends a relaxation at fixed scale.
struct RelaxLimits {
  double overlap_tolerance = 1e-4;  // valid once the largest relative overlap is at most this
  long max_steps = 0;
  double jam_ratio = 0.0;           // 0: FireParameters::jam_ratio
};

class FireMinimiser {
 public:
  explicit FireMinimiser(Engine& engine, FireParameters parameters = {}) : e_(engine), p_(parameters) {}

  // Relaxes at fixed scale; tick(sums, step) every 64 steps (progress).
  template <class Tick>
  RelaxResult relax(const RelaxLimits& limits, Tick&& tick);
  RelaxResult relax(const RelaxLimits& limits) {
    return relax(limits, [](const ForceSums&, long) {});
  }

  // A run steered by control(sums, step), called after each force evaluation: it may change the
  // engine's scale (growth) and returns false to stop (outcome valid). No jamming test.
  template <class Control, class Tick>
  RelaxResult drive(long max_steps, Control&& control, Tick&& tick);

 private:
  // Velocities to zero, FIRE's dt and α to their start, the list checked.
  void start();
  // Forces at the current state; a non-finite energy is an error.
  ForceSums evaluate();
  // FIRE's update of dt and α from the power P, then the move pass (and list check).
  void step(const FirePower& power, long step);
  // Positions back to the host when a run ends, however it ends.
  struct EndRun {
    Engine& e;
    ~EndRun() { e.end_relax(); }
  };

  Engine& e_;
  FireParameters p_;
  double dt_ = 0, alpha_ = 0;
  long n_pos_ = 0;
};

template <class Tick>
RelaxResult FireMinimiser::relax(const RelaxLimits& limits, Tick&& tick) {
  const double jam_ratio = limits.jam_ratio > 0.0 ? limits.jam_ratio : p_.jam_ratio;
  start();
  const EndRun end{e_};
  RelaxResult result;
  double stall_energy = -1.0;
  for (long k = 0;; ++k) {
    result.sums = evaluate();
    result.steps = k;
    if (result.sums.max_overlap <= limits.overlap_tolerance) {
      result.outcome = RelaxOutcome::valid;
      return result;
    }
    if (k >= limits.max_steps) return result;  // step_limit
    const FirePower power = e_.power();
    // Jammed: forces balance while overlaps remain, or the energy stalls.
    const bool balanced = k > p_.n_delay && power.ff < jam_ratio * jam_ratio * result.sums.pair_force2;
    bool stalled = false;
    if (!balanced && k % p_.stall_window == 0) {
      stalled = stall_energy > 0 && result.sums.energy > 0.99 * stall_energy;
      stall_energy = result.sums.energy;
    }
    if (balanced || stalled) {
      result.outcome = RelaxOutcome::jammed;
      return result;
    }
    if (k % 64 == 0) tick(result.sums, k);
    step(power, k);
  }
}

template <class Control, class Tick>
RelaxResult FireMinimiser::drive(long max_steps, Control&& control, Tick&& tick) {
  start();
  const EndRun end{e_};
  RelaxResult result;
  for (long k = 0;; ++k) {
    result.sums = evaluate();
    result.steps = k;
    if (!control(result.sums, k)) {
      result.outcome = RelaxOutcome::valid;
      return result;
    }
    if (k >= max_steps) return result;  // step_limit
    const FirePower power = e_.power();
    if (k % 64 == 0) tick(result.sums, k);
    step(power, k);
  }
}

}  // namespace resos::kernels
