#include "kernels/protocol.hpp"

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <numeric>
#include <sstream>
#include <stdexcept>
#include <string>

#include "kernels/contact_network.hpp"

namespace resos::kernels {

std::string format_number(double v) {
  std::ostringstream o;
  o.precision(6);
  o << v;
  return o.str();
}

namespace {

using Clock = std::chrono::steady_clock;


void check_sample(std::span<const double> d, const PackingOptions& o) {
  if (d.size() < 2) throw SampleError("a packing needs at least 2 spheres, got " + std::to_string(d.size()));
  for (std::size_t i = 0; i < d.size(); ++i)
    if (!std::isfinite(d[i]) || d[i] <= 0.0)
      throw SampleError("sphere " + std::to_string(i) + " has diameter " + format_number(d[i]) + ": diameters must be positive and finite");
  if (!(o.max_relative_overlap > 0.0) || !(o.density_tolerance > 0.0))
    throw std::invalid_argument("packing: overlap and density tolerances must be positive");
}

// The spheres sorted by radius (grid levels become contiguous ranges), ids the caller's order;
// `volume` ← Σ 4/3 π r³ of the caller's radii.
SphereState sorted_state(std::span<const double> diameters, ContactLaw law, double& volume) {
  const std::size_t n = diameters.size();
  std::vector<std::size_t> by_size(n);
  std::iota(by_size.begin(), by_size.end(), std::size_t{0});
  std::stable_sort(by_size.begin(), by_size.end(), [&](std::size_t a, std::size_t b) { return diameters[a] < diameters[b]; });
  SphereState s;
  s.resize(n);
  double v = 0.0;
  for (std::size_t k = 0; k < n; ++k) {
    const double r = 0.5 * diameters[by_size[k]];
    s.radius[k] = r;
    s.id[k] = static_cast<std::int32_t>(by_size[k]);
    // The rounding of V is part of every result (tests/test_golden.cpp): fused where the
    // machine has FMA, as the compiler contracted it when the references were recorded.
#if defined(__FMA__)
    v = std::fma(4.0 / 3.0 * std::numbers::pi * r * r, r, v);
#else
    v += 4.0 / 3.0 * std::numbers::pi * r * r * r;
#endif
  }
  volume = v;
  // Weighted law: weights ≤ 1, and 1 between equal spheres (forces.hpp).
  s.contact_radius = law == ContactLaw::weighted ? s.radius[n - 1] : 0.0;
  return s;
}

// std(d)/mean(d) by Welford's update, for the annealing switch.
double polydispersity_of(const SphereState& s) {
  double d_mean = 0.0, d_var = 0.0;
  for (std::size_t k = 0; k < s.size(); ++k) {
    const double d = 2.0 * s.radius[k], step = d - d_mean;
    d_mean += step / static_cast<double>(k + 1);
    d_var += step * (d - d_mean);
  }
  return std::sqrt(d_var / static_cast<double>(s.size())) / d_mean;
}

}  // namespace

SampleBox::SampleBox(const SphereState& s, double volume)
    : n_(s.size()), volume_(volume), r_max_(s.radius[n_ - 1]), r_second_(s.radius[n_ - 2]) {
  phi_limit_ = volume_ * std::pow(0.5 * (1.0 - 1e-9) / (r_max_ + r_second_), 3);
}

SampleError SampleBox::too_large(double phi) const {
  const double L = 1.0 / scale_for(phi);  // box edge in the caller's unit
  const double r_pair = r_max_ + r_second_;
  std::ostringstream o;
  o.precision(4);
  o << "the largest spheres (d = " << 2 * r_max_ << " and " << 2 * r_second_
    << ") are too large for the periodic box: at packing density " << phi << " the box edge is L = " << L
    << ", and the minimum-image convention needs R_i + R_j < L/2 (here (R_i+R_j)/L = " << r_pair / L
    << "). What would fit: d_max below " << 0.5 * L << " for this N, or about N = "
    << static_cast<long long>(std::ceil(static_cast<double>(n_) * std::pow(2.0 * r_pair / L / 0.8, 3)))
    << " spheres for d_max/L = 0.4 if the coarse tail is thin (it is not for volume-heavy tails:"
    << " use the RESOS estimate with its boundary window instead)";
  return SampleError(o.str());
}

void ProgressReporter::report(const char* stage, double phi, const ForceSums& sums, double upper, long steps, bool force) {
  if (!o_.progress) return;
  const auto now = Clock::now();
  if (!force && now - last_ < std::chrono::milliseconds(200)) return;
  last_ = now;
  o_.progress({stage, phi, sums.max_overlap, upper, steps, std::chrono::duration<double>(now - t0_).count()});
}

// ---- Step 2: growth -------------------------------------------------------------------------

double GrowthController::initial_overlap(const PackingOptions& o, bool anneal) {
  return std::max(anneal ? o.anneal_overlap : o.compression_overlap, 2 * o.max_relative_overlap);
}

GrowthController::GrowthController(const PackingOptions& o, bool anneal, const SampleBox& box, Engine& engine, double phi,
                                   long step)
    : o_(o), box_(box), engine_(engine), anneal_(anneal), tol_(o.max_relative_overlap), rate_(o.compression_step),
      phi_(phi), delta_star_(initial_overlap(o, anneal)), check_step_(step), overlap_step_(step), check_phi_(phi) {}

bool GrowthController::control(const ForceSums& sums, long at) {
  if (at >= o_.max_steps)
    throw std::runtime_error("packing engine: step limit reached before jamming (max_steps = " + std::to_string(o_.max_steps) + ")");
  const bool at_target = o_.target_density > 0 && phi_ >= o_.target_density;
  if (sums.max_overlap <= tol_ && (phase_ != Phase::grow || at_target)) {
    reached_target_ = phase_ == Phase::hold || at_target;
    finished_ = true;
    return false;
  }
  if (!check_stall(at)) return false;
  if (phase_ == Phase::hold) {
    if (at - hold_step_ > 4000) phase_ = Phase::settle;  // cannot relax at the target
    return true;
  }
  if (phase_ == Phase::settle) {
    const double decay = anneal_ && delta_star_ > o_.anneal_floor ? o_.anneal_decay : 0.99;
    delta_star_ = std::max(0.5 * tol_, delta_star_ * decay);
  }
  const double next = next_density(sums, at);
  if (next >= box_.phi_limit()) throw box_.too_large(phi_);
  phi_ = next;
  engine_.state().scale = box_.scale_for(phi_);
  return true;
}

bool GrowthController::check_stall(long at) {
  if (phase_ != Phase::grow || at - check_step_ < window_) return true;
  const bool stalled = !falling_ && phi_ < check_phi_ * (1.0 + 0.01 * rate_ * static_cast<double>(window_));
  check_phi_ = phi_;
  check_step_ = at;
  if (!stalled) return true;
  // Jammed, or held by force chains in unstable balance: the network is judged on the host.
  if (kicks_ < o_.max_kicks) {
    check_network_ = true;
    return false;
  }
  phase_ = Phase::settle;
  return true;
}

double GrowthController::next_density(const ForceSums& sums, long at) {
  // φ ← φ·(1 + rate·clamp(1 − δ/δ*, −1, 1)); shrink only once the largest overlap has stopped
  // falling (a small sphere leaving a large one it started inside): until then hold φ.
  double drive = std::clamp(1.0 - sums.max_overlap / delta_star_, -1.0, 1.0);
  if (at - overlap_step_ >= 50) {
    falling_ = sums.max_overlap < 0.9 * overlap_then_;
    overlap_then_ = sums.max_overlap;
    overlap_step_ = at;
  }
  if (drive < 0 && falling_) drive = 0.0;
  double next = phi_ * (1.0 + rate_ * drive);
  if (phase_ == Phase::grow && o_.target_density > 0 && next >= o_.target_density) {
    next = o_.target_density;
    phase_ = Phase::hold;
    hold_step_ = at;
  }
  return next;
}

void GrowthController::after_run(SplitMix& rng) {
  if (!check_network_) return;
  check_network_ = false;
  if (contact_network(engine_.state(), engine_.list(), engine_.threads()).rigid()) {
    phase_ = Phase::settle;
  } else {
    kick_overlapping(engine_.state(), engine_.list(), rng);
    ++kicks_;
  }
}

// ---- The protocol ---------------------------------------------------------------------------

JammingProtocol::JammingProtocol(std::span<const double> diameters, const PackingOptions& options)
    : o_(options), t0_(Clock::now()), progress_(options, t0_), rng_{options.seed * 0x2545F4914F6CDD1DULL + 0x1234567ULL} {
  check_sample(diameters, o_);
  plan_ = plan_device(o_.device, o_.force_device_kernels);
  threads_ = o_.threads > 0 ? o_.threads : omp_get_max_threads();
  double volume = 0.0;
  SphereState s = sorted_state(diameters, o_.contact_law, volume);
  box_.emplace(s, volume);
  polydispersity_ = polydispersity_of(s);
  anneal_ = o_.anneal == Anneal::on || (o_.anneal == Anneal::automatic && polydispersity_ >= o_.anneal_polydispersity);
  // No random close packing, of any size distribution, is looser than ~0.55: a sample whose
  // largest pair caps the density below that cannot jam in a valid periodic box.
  if (box_->phi_limit() < 0.55) throw box_->too_large(box_->phi_limit());
  // The quench starts above the jamming density of near-monodisperse samples (the density
  // found grows with the quench's start, Chaudhuri et al. 2010); broader samples jam higher.
  phi_ = std::min(o_.initial_density, 0.9 * box_->phi_limit());
  peak_ = phi_;
  s.scale = box_->scale_for(phi_);
  engine_.emplace(std::move(s), threads_, plan_);
  engine_->set_list_mover_share(o_.list_mover_share);
  fire_.emplace(*engine_);
  // Placed once the scale is known: small centres stay out of large spheres.
  engine_->place(rng_);
  engine_->reorder();
}

void JammingProtocol::quench() {
  const RelaxLimits limits{GrowthController::initial_overlap(o_, anneal_), o_.quench_steps};
  steps_ += fire_->relax(limits, ticker("relax")).steps;
  engine_->reorder();
}

void JammingProtocol::grow() {
  GrowthController growth(o_, anneal_, *box_, *engine_, phi_, steps_);
  while (!growth.finished()) {
    const auto control = [&](const ForceSums& sums, long k) {
      progress_.report(growth.stage(), growth.phi(), sums, phi_jammed_, steps_ + k, false);
      const bool go = growth.control(sums, steps_ + k);
      phi_ = growth.phi();
      peak_ = std::max(peak_, phi_);
      return go;
    };
    const auto tick = [&](const ForceSums& sums, long k) {
      progress_.report(growth.stage(), phi_, sums, phi_jammed_, steps_ + k, false);
    };
    const RelaxResult r = fire_->drive(o_.max_steps - steps_, control, tick);
    steps_ += r.steps;
    if (r.outcome == RelaxOutcome::step_limit) throw std::runtime_error("packing engine: step limit reached before jamming");
    growth.after_run(rng_);
  }
  reached_target_ = growth.reached_target();
  phi_ = growth.phi();
  phi_valid_ = phi_;
  keep_valid_state();
}

void JammingProtocol::keep_valid_state() {
  const SphereState& s = engine_->state();
  best_x_ = s.x;
  best_y_ = s.y;
  best_z_ = s.z;
}

// Step 3: from the valid state, fixed-φ trials relaxed to the tolerance: compress by
// `refine_step` while trials relax, then bisect between the densest valid and the loosest
// jammed trial until the gap is below density_tolerance (O'Hern et al. 2003). Each trial goes
// on from the last trial's state (warm start), or after a jammed one from the densest valid.
void JammingProtocol::refine() {
  double dphi = o_.refine_step;
  while (!reached_target_ && o_.refine_step > 0) {
    if (phi_jammed_ > 0 && phi_jammed_ - phi_valid_ <= o_.density_tolerance * phi_valid_) break;
    phi_ = phi_jammed_ > 0 ? 0.5 * (phi_valid_ + phi_jammed_) : phi_valid_ * (1.0 + dphi);
    if (o_.target_density > phi_valid_) phi_ = std::min(phi_, o_.target_density);
    if (phi_ >= box_->phi_limit()) {
      if (phi_valid_ >= box_->phi_limit() * (1 - 1e-9)) throw box_->too_large(phi_valid_);
      phi_ = box_->phi_limit();
    }
    const char* stage = phi_jammed_ > 0 ? "bisect" : "refine";
    peak_ = std::max(peak_, phi_);
    SphereState& s = engine_->state();
    s.scale = box_->scale_for(phi_);
    const long budget = std::min<long>(o_.refine_budget, o_.max_steps - steps_);
    if (budget <= 0) throw std::runtime_error("packing engine: step limit reached (max_steps)");
    const RelaxResult r = trial(budget);
    if (r.outcome == RelaxOutcome::valid) {
      phi_valid_ = phi_;
      keep_valid_state();
      if (o_.target_density > 0 && phi_ >= o_.target_density) reached_target_ = true;
      // Still compressible: double the step (up to 16×) so that a state that settled low
      // climbs back in a few trials rather than dozens.
      dphi = std::min(2.0 * dphi, 16.0 * o_.refine_step);
    } else {
      phi_jammed_ = phi_;
      // Warm start: the next, looser trial goes on from the jammed trial's relaxed state;
      // otherwise from the last valid state (the jammed trial's overlaps left behind).
      if (!o_.refine_warm_start) {
        s.x = best_x_;
        s.y = best_y_;
        s.z = best_z_;
      }
    }
    progress_.report(stage, phi_, r.sums, phi_jammed_, steps_, true);
  }
}

RelaxResult JammingProtocol::trial(long budget) {
  const char* stage = phi_jammed_ > 0 ? "bisect" : "refine";
  RelaxResult r = fire_->relax({o_.max_relative_overlap, budget, o_.jam_ratio}, ticker(stage));
  steps_ += r.steps;
  // Held only by force chains in unstable balance (not a rigid backbone): kick, relax again.
  for (int kick = 0; kick < o_.max_kicks && r.outcome != RelaxOutcome::valid && steps_ + budget < o_.max_steps; ++kick) {
    if (contact_network(engine_->state(), engine_->list(), engine_->threads()).rigid()) break;
    const double energy_before = r.sums.energy;
    kick_overlapping(engine_->state(), engine_->list(), rng_);
    // A freed saddle relaxes within a few hundred steps: a quarter of the trial's budget.
    r = fire_->relax({o_.max_relative_overlap, std::max<long>(budget / 4, 200), o_.jam_ratio}, ticker(stage));
    steps_ += r.steps;
    // Kicks that do not halve the energy left are not freeing a saddle: the trial is jammed.
    if (r.sums.energy > 0.5 * energy_before) break;
  }
  return r;
}

// Step 4: back to the caller's order and unit (L = 1/scale). The engine is released before the
// output's arrays are allocated, and before the independent check allocates its own: a
// packing's peak memory is the engine's (≤ 300 bytes per sphere at 10^6).
Packing JammingProtocol::release() {
  Packing out;
  out.packing_density = phi_valid_;
  out.upper_bound = phi_jammed_;
  out.reached_target = reached_target_;
  out.peak_density = peak_;
  out.annealed = anneal_;
  out.polydispersity = polydispersity_;
  out.steps = steps_;
  const NeighbourList& list = engine_->list();
  out.neighbour_rebuilds = list.builds();
  out.neighbour_updates = list.updates();
  out.pairs_per_sphere = static_cast<double>(list.pairs()) / static_cast<double>(engine_->state().size());
  out.grid_levels = static_cast<int>(engine_->levels().size());
  out.threads = threads_;
  out.device = plan_.label;
  out.device_note = plan_.note;
  out.num_devices = plan_.num_devices;
  out.ran_on_initial_device = plan_.initial_device;
  const std::vector<std::int32_t> id = std::move(engine_->state().id);
  fire_.reset();
  engine_.reset();
  const std::size_t n = id.size();
  const double scale = box_->scale_for(phi_valid_);
  out.box_length = 1.0 / scale;
  out.x.resize(n); out.y.resize(n); out.z.resize(n);
  for (std::size_t k = 0; k < n; ++k) {
    const auto i = static_cast<std::size_t>(id[k]);
    out.x[i] = best_x_[k] / scale;
    out.y[i] = best_y_[k] / scale;
    out.z[i] = best_z_[k] / scale;
  }
  std::vector<double>().swap(best_x_);
  std::vector<double>().swap(best_y_);
  std::vector<double>().swap(best_z_);
  return out;
}

}  // namespace resos::kernels
