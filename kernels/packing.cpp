// The jamming protocol (DESIGN §9): random start, compression while the state can be relaxed
// to overlap-free, then bisection between the densest valid and the loosest jammed density
// (O'Hern et al. 2003), each trial relaxed by FIRE from the previous state.
#include "kernels/packing.hpp"

#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numbers>
#include <numeric>
#include <optional>
#include <sstream>
#include <cstdio>
#include <cstdlib>

#include "kernels/contact_network.hpp"
#include "kernels/fire.hpp"
#include "kernels/initial_placement.hpp"
#include "kernels/random.hpp"
#include "kernels/forces.hpp"
#include "kernels/forces_device.hpp"
#include "kernels/neighbour_list.hpp"
#include "kernels/packing_device.hpp"
#include "kernels/sphere_state.hpp"

namespace resos::kernels {

namespace {

using Clock = std::chrono::steady_clock;

std::string fmt(double v) {
  std::ostringstream o;
  o.precision(6);
  o << v;
  return o.str();
}

void check_sample(std::span<const double> d) {
  if (d.size() < 2) throw SampleError("a packing needs at least 2 spheres, got " + std::to_string(d.size()));
  for (std::size_t i = 0; i < d.size(); ++i)
    if (!std::isfinite(d[i]) || d[i] <= 0.0)
      throw SampleError("sphere " + std::to_string(i) + " has diameter " + fmt(d[i]) + ": diameters must be positive and finite");
}

}  // namespace

void apply_accuracy(PackingOptions& options, Accuracy accuracy) {
  const PackingOptions defaults;
  switch (accuracy) {
    case Accuracy::fast:
      options.refine_step = 0;
      options.quench_steps = defaults.quench_steps;
      options.density_tolerance = defaults.density_tolerance;
      options.anneal_decay = defaults.anneal_decay;
      break;
    case Accuracy::standard:
      options.refine_step = defaults.refine_step;
      options.quench_steps = defaults.quench_steps;
      options.density_tolerance = defaults.density_tolerance;
      options.refine_budget = defaults.refine_budget;
      options.anneal_decay = defaults.anneal_decay;
      break;
    case Accuracy::fine:
      options.refine_step = 1e-3;
      options.quench_steps = 3000;
      options.density_tolerance = 1e-4;
      options.refine_budget = 4000;
      options.anneal_decay = 0.9998;
      break;
  }
}

Packing pack(std::span<const double> diameters, const PackingOptions& options) {
  const auto t0 = Clock::now();
  check_sample(diameters);
  if (!(options.max_relative_overlap > 0.0) || !(options.density_tolerance > 0.0))
    throw std::invalid_argument("packing: overlap and density tolerances must be positive");
  const DevicePlan plan = plan_device(options.device, options.force_device_kernels);
  const int threads = options.threads > 0 ? options.threads : omp_get_max_threads();
  const std::size_t n = diameters.size();

  // Spheres sorted by radius: grid levels become contiguous ranges.
  std::vector<std::size_t> by_size(n);
  std::iota(by_size.begin(), by_size.end(), std::size_t{0});
  std::stable_sort(by_size.begin(), by_size.end(), [&](std::size_t a, std::size_t b) { return diameters[a] < diameters[b]; });
  SphereState s;
  s.resize(n);
  double volume = 0.0;  // Σ 4/3 π r³ of the caller's radii
  for (std::size_t k = 0; k < n; ++k) {
    s.radius[k] = 0.5 * diameters[by_size[k]];
    s.id[k] = static_cast<std::int32_t>(by_size[k]);
    volume += 4.0 / 3.0 * std::numbers::pi * s.radius[k] * s.radius[k] * s.radius[k];
  }
  // Weighted law: weights ≤ 1, and 1 between equal spheres (forces.hpp).
  s.contact_radius = options.contact_law == ContactLaw::weighted ? s.radius[n - 1] : 0.0;
  std::vector<GridLevel> levels = make_levels(s.radius);
  double d_mean = 0.0, d_var = 0.0;  // std(d)/mean(d) by Welford's update, for the annealing switch
  for (std::size_t k = 0; k < n; ++k) {
    const double d = 2.0 * s.radius[k], step = d - d_mean;
    d_mean += step / static_cast<double>(k + 1);
    d_var += step * (d - d_mean);
  }
  const double polydispersity = std::sqrt(d_var / static_cast<double>(n)) / d_mean;
  const bool anneal = options.anneal == Anneal::on ||
                      (options.anneal == Anneal::automatic && polydispersity >= options.anneal_polydispersity);
  const auto scale_for = [&](double phi) { return std::cbrt(phi / volume); };  // L = 1: φ = scale³·V

  // Minimum image needs R_i + R_j < L/2 for the two largest spheres.
  const double r_pair = s.radius[n - 1] + s.radius[n - 2];
  const double phi_limit = volume * std::pow(0.5 * (1.0 - 1e-9) / r_pair, 3);
  auto too_large = [&](double phi) {
    const double L = 1.0 / scale_for(phi);  // box edge in the caller's unit
    std::ostringstream o;
    o.precision(4);
    o << "the largest spheres (d = " << 2 * s.radius[n - 1] << " and " << 2 * s.radius[n - 2]
      << ") are too large for the periodic box: at packing density " << phi << " the box edge is L = " << L
      << ", and the minimum-image convention needs R_i + R_j < L/2 (here (R_i+R_j)/L = " << r_pair / L
      << "). What would fit: d_max below " << 0.5 * L << " for this N, or about N = "
      << static_cast<long long>(std::ceil(static_cast<double>(n) * std::pow(2.0 * r_pair / L / 0.8, 3)))
      << " spheres for d_max/L = 0.4 if the coarse tail is thin (it is not for volume-heavy tails:"
      << " use the RESOS estimate with its boundary window instead)";
    return SampleError(o.str());
  };
  // Start of the quench: the random structure is relaxed at φ_start, above the jamming density
  // of near-monodisperse samples (the jamming density found grows with the quench's start,
  // Chaudhuri et al. 2010); broader samples jam higher and are compressed from there.
  double phi_start = options.initial_density;
  // No random close packing, of any size distribution, is looser than ~0.55: a sample whose
  // largest pair caps the density below that cannot jam in a valid periodic box.
  if (phi_limit < 0.55) throw too_large(phi_limit);
  phi_start = std::min(phi_start, 0.9 * phi_limit);

  // Random start (placed once the scale is known: small centres stay out of large spheres).
  SplitMix rng{options.seed * 0x2545F4914F6CDD1DULL + 0x1234567ULL};
  const FireParameters fire_parameters;
  NeighbourList list(0.2);
  ForceField forces;
  FireMinimiser fire(fire_parameters, threads);
  double phi = phi_start;
  s.scale = scale_for(phi);
  place_spheres(s, levels, rng);
  spatial_order(s, levels, s.scale, list.skin_factor());
  // Device: the state stays resident for the whole packing; FIRE moves only scalars and,
  // at list builds and trial ends, positions. On the host the device kernels sum in as many
  // ranges as there are threads (the CPU kernels' bits at one thread); on a GPU, 64 spheres each.
  std::optional<DeviceResidency> resident;
  std::optional<DeviceForceField> device_forces;
  if (plan.device_kernels) {
    resident.emplace(s, plan.device_number);
    const int chunks = plan.initial_device ? threads : static_cast<int>(std::max<std::size_t>(1, n / 64));
    device_forces.emplace(plan.device_number, n, chunks, !plan.initial_device);
    fire.run_on_device(&*device_forces);
  }

  Packing out;
  out.threads = threads;
  out.device = plan.label;
  out.device_note = plan.note;
  out.num_devices = plan.num_devices;
  out.ran_on_initial_device = plan.initial_device;
  out.grid_levels = static_cast<int>(levels.size());
  out.annealed = anneal;
  out.polydispersity = polydispersity;
  double phi_valid = 0.0, phi_jammed = 0.0;
  std::vector<double> best_x, best_y, best_z;
  long total_steps = 0;
  auto last_report = Clock::now();
  const char* stage = "relax";

  auto report = [&](const ForceSums& sums, long steps_now, bool force) {
    if (!options.progress) return;
    const auto now = Clock::now();
    if (!force && now - last_report < std::chrono::milliseconds(200)) return;
    last_report = now;
    options.progress({stage, phi, sums.max_overlap, phi_jammed, total_steps + steps_now,
                      std::chrono::duration<double>(now - t0).count()});
  };

  const auto tick = [&](const ForceSums& sums, long k) { report(sums, k, false); };

  // Overlap-controlled growth: one continuous FIRE run in which φ grows by up to
  // `compression_step` per step while the largest overlap stays below δ*, and shrinks when it
  // is above (φ ← φ·(1 + rate·clamp(1 − δ/δ*, −1, 1))). At jamming the relaxation cannot keep
  // up and φ stalls: then δ* is lowered until the state is valid (max overlap ≤ tolerance),
  // which leaves φ just above the jamming density of the structure found.
  // Early stop: at the target density growth is held, and the first valid state ends the run.
  enum class Phase { grow, settle, hold };
  Phase phase = Phase::grow;
  const double tol = options.max_relative_overlap;
  // Annealed (mixed sizes): grow at larger overlaps and deflate slowly (PackingOptions::anneal).
  double delta_star = std::max(anneal ? options.anneal_overlap : options.compression_overlap, 2 * tol);
  const double rate = options.compression_step;
  const long window = 200;
  long check_step = 0, hold_step = 0;
  double check_phi = phi;
  bool finished = false;
  bool check_network = false;  // growth stalled: judge the contact network between relax runs
  int growth_kicks = 0;
  // First: relax the random start (huge overlaps) to the loose level.
  {
    const RelaxResult r = fire.relax(s, levels, list, forces, delta_star, options.quench_steps,
                                     tick);
    total_steps += r.steps;
    spatial_order(s, levels, s.scale, list.skin_factor());
    list.invalidate();
  }
  stage = "compress";
  check_step = total_steps;
  long overlap_step = total_steps;
  double overlap_then = 1e300;
  bool falling = true;
  auto control = [&](const ForceSums& sums, long k) {
    const long at = total_steps + k;
    if (at >= options.max_steps)
      throw std::runtime_error("packing engine: step limit reached before jamming (max_steps = " + std::to_string(options.max_steps) + ")");
    report(sums, k, false);
    if (sums.max_overlap <= tol) {
      if (phase != Phase::grow || (options.target_density > 0 && phi >= options.target_density)) {
        out.reached_target = phase == Phase::hold || (options.target_density > 0 && phi >= options.target_density);
        finished = true;
        return false;
      }
    }
    if (phase == Phase::grow && at - check_step >= window) {
      const bool stalled = !falling && phi < check_phi * (1.0 + 0.01 * rate * static_cast<double>(window));
      check_phi = phi;
      check_step = at;
      if (stalled) {
        // Jammed, or held by force chains in unstable balance. The relax returns so that the
        // contact network is judged on the host (positions synced) between runs.
        if (growth_kicks < options.max_kicks) {
          check_network = true;
          return false;
        }
        phase = Phase::settle;
        stage = "settle";
      }
    }
    if (phase == Phase::hold) {
      if (at - hold_step > 4000) { phase = Phase::settle; stage = "settle"; }  // cannot relax at target
      return true;
    }
    if (phase == Phase::settle) {
      const double decay = anneal && delta_star > options.anneal_floor ? options.anneal_decay : 0.99;
      delta_star = std::max(0.5 * tol, delta_star * decay);
    }
    // Shrink only when the relaxation has stalled: while the largest overlap still falls
    // (a small sphere leaving a large one it started inside), hold φ instead.
    double drive = std::clamp(1.0 - sums.max_overlap / delta_star, -1.0, 1.0);
    if (at - overlap_step >= 50) {
      falling = sums.max_overlap < 0.9 * overlap_then;
      overlap_then = sums.max_overlap;
      overlap_step = at;
    }
    if (drive < 0 && falling) drive = 0.0;
    double next = phi * (1.0 + rate * drive);
    if (phase == Phase::grow && options.target_density > 0 && next >= options.target_density) {
      next = options.target_density;
      phase = Phase::hold;
      stage = "hold";
      hold_step = at;
    }
    if (next >= phi_limit) throw too_large(phi);
    phi = next;
    s.scale = scale_for(phi);
    return true;
  };
  while (!finished) {
    const RelaxResult r = fire.relax(s, levels, list, forces, tol, options.max_steps - total_steps,
                                     tick, 0.0, control);
    total_steps += r.steps;
    if (r.outcome == RelaxOutcome::step_limit) throw std::runtime_error("packing engine: step limit reached before jamming");
    if (check_network) {
      check_network = false;
      if (contact_network(s, list).rigid()) {
        phase = Phase::settle;
        stage = "settle";
      } else {
        kick_overlapping(s, list, rng);
        ++growth_kicks;
      }
    }
  }
  phi_valid = phi;
  best_x = s.x; best_y = s.y; best_z = s.z;

  // Refinement: from the valid state, fixed-φ trials relaxed to the tolerance: compress by
  // `refine_step` while trials relax, then bisect between the densest valid and the loosest
  // jammed trial until the gap is below density_tolerance (O'Hern et al. 2003).
  double dphi = options.refine_step;
  while (!out.reached_target && options.refine_step > 0) {
    if (phi_jammed > 0 && phi_jammed - phi_valid <= options.density_tolerance * phi_valid) break;
    phi = phi_jammed > 0 ? 0.5 * (phi_valid + phi_jammed) : phi_valid * (1.0 + dphi);
    if (options.target_density > phi_valid) phi = std::min(phi, options.target_density);
    if (phi >= phi_limit) {
      if (phi_valid >= phi_limit * (1 - 1e-9)) throw too_large(phi_valid);
      phi = phi_limit;
    }
    stage = phi_jammed > 0 ? "bisect" : "refine";
    s.scale = scale_for(phi);
    const long budget = std::min<long>(options.refine_budget, options.max_steps - total_steps);
    if (budget <= 0) throw std::runtime_error("packing engine: step limit reached (max_steps)");
    RelaxResult r = fire.relax(s, levels, list, forces, tol, budget, tick, options.jam_ratio);
    total_steps += r.steps;
    // Held only by force chains in unstable balance (not a rigid backbone): kick, relax again.
    for (int kick = 0; kick < options.max_kicks && r.outcome != RelaxOutcome::valid && total_steps + budget < options.max_steps; ++kick) {
      const ContactNetwork net = contact_network(s, list);
      if (net.rigid()) break;
      const double energy_before = r.sums.energy;
      kick_overlapping(s, list, rng);
      // A freed saddle relaxes within a few hundred steps; a quarter of the trial's budget.
      r = fire.relax(s, levels, list, forces, tol, std::max<long>(budget / 4, 200), tick, options.jam_ratio);
      total_steps += r.steps;
      // Kicks that do not halve the energy left are not freeing a saddle: the trial is jammed.
      if (r.sums.energy > 0.5 * energy_before) break;
    }
    if (r.outcome == RelaxOutcome::valid) {
      phi_valid = phi;
      best_x = s.x; best_y = s.y; best_z = s.z;
      if (options.target_density > 0 && phi >= options.target_density) out.reached_target = true;
      // Still compressible: double the step (up to 16×) so a state that settled low climbs
      // back in a few trials rather than dozens.
      dphi = std::min(2.0 * dphi, 16.0 * options.refine_step);
    } else {
      phi_jammed = phi;
      // Continue from the last valid state: the jammed trial's overlaps would bias the next one.
      s.x = best_x; s.y = best_y; s.z = best_z;
    }
    report(r.sums, 0, true);
  }

  // Back to the caller's order and unit: L = 1/scale.
  const double scale = scale_for(phi_valid);
  out.box_length = 1.0 / scale;
  out.x.resize(n); out.y.resize(n); out.z.resize(n);
  for (std::size_t k = 0; k < n; ++k) {
    const auto i = static_cast<std::size_t>(s.id[k]);
    out.x[i] = best_x[k] / scale;
    out.y[i] = best_y[k] / scale;
    out.z[i] = best_z[k] / scale;
  }
  out.packing_density = phi_valid;
  out.upper_bound = phi_jammed;
  out.steps = total_steps;
  out.neighbour_rebuilds = list.builds();
  out.pairs_per_sphere = static_cast<double>(list.pairs()) / static_cast<double>(n);
  // The engine's arrays are done with: release them before the verification pass allocates
  // its own (peak memory per sphere).
  const double d_max = 2.0 * s.radius[n - 1];
  // Device copies first: their mappings are keyed by the host arrays' addresses.
  fire.run_on_device(nullptr);
  device_forces.reset();
  resident.reset();
  s = SphereState{};
  list = NeighbourList{};
  forces = ForceField{};
  std::vector<double>().swap(best_x);
  std::vector<double>().swap(best_y);
  std::vector<double>().swap(best_z);
  stage = "verify";
  out.max_relative_overlap = std::max(0.0, max_relative_overlap(out.x, out.y, out.z, diameters, out.box_length));
  if (out.max_relative_overlap > options.max_relative_overlap * (1 + 1e-9))
    throw std::runtime_error("packing engine: independent check found overlap " + fmt(out.max_relative_overlap) +
                             " above the tolerance " + fmt(options.max_relative_overlap));
  const double dmax_over_l = d_max / out.box_length;
  if (dmax_over_l > 0.25)
    out.warnings.push_back("d_max/L = " + fmt(dmax_over_l) + " > 0.25: finite-size effects on the density are likely");
  out.seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  return out;
}

}  // namespace resos::kernels
