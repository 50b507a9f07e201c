#include "kernels/fire.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace resos::kernels {

void FireMinimiser::start() {
  e_.start_relax();
  dt_ = p_.dt_start;
  alpha_ = p_.alpha_start;
  n_pos_ = 0;
}

ForceSums FireMinimiser::evaluate() {
  const ForceSums sums = e_.forces();
  if (!std::isfinite(sums.energy)) throw std::runtime_error("packing engine: non-finite overlap energy");
  return sums;
}

void FireMinimiser::step(const FirePower& power, long k) {
  const double P = power.P, aa = power.aa;
  double vv = power.vv;
  double back = 0.0;  // x -= back·v before the velocity step (FIRE's retreat on P ≤ 0)
  if (P > 0) {
    if (++n_pos_ > p_.n_delay) {
      dt_ = std::min(dt_ * p_.f_inc, p_.dt_max);
      alpha_ *= p_.f_alpha;
    }
  } else {
    n_pos_ = 0;
    if (k >= p_.n_delay) dt_ = std::max(dt_ * p_.f_dec, p_.dt_min);
    alpha_ = p_.alpha_start;
    back = 0.5 * dt_;
    vv = 0.0;
  }
  const double keep = P > 0 ? 1.0 : 0.0;  // v ← 0 on retreat
  // |v + dt·a| after the velocity step, for the mixing v ← (1−α)v + α|v| â.
  const double vnew = std::sqrt(std::max(0.0, keep * (vv + 2 * dt_ * P) + dt_ * dt_ * aa));
  const double mix = aa > 0 ? alpha_ * vnew / std::sqrt(aa) : 0.0;
  e_.move({dt_, back, keep, 1.0 - alpha_, mix});
}

}  // namespace resos::kernels
