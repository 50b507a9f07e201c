// Overlap forces (kernels/forces.hpp) against finite differences of the energy and brute force,
// and the FIRE minimiser (kernels/fire.hpp).
#include <doctest/doctest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "test_states.hpp"
#include "kernels/contact_compaction.hpp"
#include "kernels/engine.hpp"
#include "kernels/fire.hpp"
#include "kernels/forces.hpp"
#include "kernels/neighbour_list.hpp"
#include "kernels/sphere_state.hpp"

using namespace resos::kernels;
using resos_test::log_uniform_radii;
using resos_test::random_state;
using resos_test::random_state_at;
using resos_test::scale_for;

namespace {


// U = Σ_pairs w_ij (1 − r/σ)² over all pairs in contact, by brute force (docs/engine.md, "Forces"), with
// w_ij = 1 (plain law, contact_radius 0) or R*·σ²/(2 r_c³), R* = r_i r_j/(r_i + r_j).
struct Brute {
  double energy = 0, max_overlap = 0, pair_force2 = 0;
  long contacts = 0;
  std::vector<double> stiffness;  // Σ_contacts 2w/σ_ij² per sphere
};
Brute brute_energy(const SphereState& s) {
  Brute b;
  b.stiffness.assign(s.size(), 0.0);
  const double rc = s.contact_radius;
  for (std::size_t i = 0; i < s.size(); ++i)
    for (std::size_t j = i + 1; j < s.size(); ++j) {
      const double dx = min_image(s.x[i] - s.x[j]), dy = min_image(s.y[i] - s.y[j]), dz = min_image(s.z[i] - s.z[j]);
      const double sigma = s.scale * (s.radius[i] + s.radius[j]);
      const double width = sigma;  // δ = 1 − r/σ (docs/engine.md, "Forces")
      const double delta = (sigma - std::sqrt(dx * dx + dy * dy + dz * dz)) / width;
      if (delta <= 0) continue;
      const double ri = s.radius[i], rj = s.radius[j];
      const double w = rc > 0 ? (ri * rj / (ri + rj)) * (ri + rj) * (ri + rj) / (2 * rc * rc * rc) : 1.0;
      b.energy += w * delta * delta;
      b.max_overlap = std::max(b.max_overlap, delta);
      b.pair_force2 += (2 * w * delta / width) * (2 * w * delta / width);
      ++b.contacts;
      b.stiffness[i] += 2 * w / (width * width);
      b.stiffness[j] += 2 * w / (width * width);
    }
  return b;
}

// Two spheres at (x_k, y_k, z_k) with radii r_k, in the unit cube (scale 1).
SphereState two_spheres(std::array<double, 2> x, std::array<double, 2> y, std::array<double, 2> z,
                        std::array<double, 2> radius) {
  SphereState s;
  s.resize(2);
  s.x = {x[0], x[1]};
  s.y = {y[0], y[1]};
  s.z = {z[0], z[1]};
  s.radius = {radius[0], radius[1]};
  s.id = {0, 1};
  s.scale = 1.0;
  return s;
}

struct Setup {
  SphereState s;
  std::vector<GridLevel> levels;
  NeighbourList list{0.2};
  ForceField forces;
  explicit Setup(SphereState state, int threads = 1) : s(std::move(state)) {
    levels = make_levels(s.radius);
    list.build(s, levels, threads);
  }
};

bool all_finite(const std::vector<double>& v) {
  return std::all_of(v.begin(), v.end(), [](double a) { return std::isfinite(a); });
}

// F_i = −∂U/∂x_i: central differences of the energy, with the list held fixed.
void check_finite_differences(Setup& w, const std::vector<std::size_t>& spheres, double h) {
  w.forces.compute(w.s, w.list, 1);
  const std::vector<double> fx = w.forces.fx(), fy = w.forces.fy(), fz = w.forces.fz();
  double fmax = 0;
  for (std::size_t i = 0; i < w.s.size(); ++i) fmax = std::max({fmax, std::abs(fx[i]), std::abs(fy[i]), std::abs(fz[i])});
  REQUIRE(fmax > 0);
  int checked = 0;
  for (std::size_t i : spheres) {
    for (int axis = 0; axis < 3; ++axis) {
      std::vector<double>& c = axis == 0 ? w.s.x : axis == 1 ? w.s.y : w.s.z;
      const double keep = c[i];
      c[i] = keep + h;
      const double up = w.forces.compute(w.s, w.list, 1).energy;
      c[i] = keep - h;
      const double down = w.forces.compute(w.s, w.list, 1).energy;
      c[i] = keep;
      const double numeric = -(up - down) / (2 * h);
      const double analytic = axis == 0 ? fx[i] : axis == 1 ? fy[i] : fz[i];
      CAPTURE(i);
      CAPTURE(axis);
      // Error of central differences ~ h²·U''' ; relative to the largest force in the system.
      CHECK(std::abs(numeric - analytic) <= 1e-5 * std::max(fmax, std::abs(analytic)));
      checked += analytic != 0.0;
    }
  }
  CHECK(checked >= static_cast<int>(spheres.size()));  // most spheres chosen are in contact
}

}  // namespace

TEST_CASE("forces: energy, max overlap and force scale equal brute force over all pairs") {
  for (double rc : {0.0, 1.0, 0.37})
  for (double phi : {0.3, 0.7, 1.2}) {
    CAPTURE(rc);
    CAPTURE(phi);
    std::vector<double> r(800);
    for (std::size_t k = 0; k < r.size(); ++k) r[k] = k % 4 == 0 ? 1.0 : 0.3 + 0.1 * static_cast<double>(k % 7);
    SphereState state = random_state_at(r, phi, 101);
    state.contact_radius = rc;
    Setup w(std::move(state));
    const ForceSums sums = w.forces.compute(w.s, w.list, 1);
    const Brute b = brute_energy(w.s);
    REQUIRE(b.energy > 0);
    CHECK(sums.energy == doctest::Approx(b.energy).epsilon(1e-12));
    CHECK(sums.max_overlap == doctest::Approx(b.max_overlap).epsilon(1e-12));
    CHECK(sums.pair_force2 == doctest::Approx(b.pair_force2).epsilon(1e-12));
    // FIRE's preconditioner: the contact stiffness Σ_contacts 2w/σ_ij² of each sphere.
    const std::vector<double> km = w.forces.stiffness(), fx = w.forces.fx(), fy = w.forces.fy(), fz = w.forces.fz();
    REQUIRE(km.size() == w.s.size());
    long wrong = 0;
    for (std::size_t i = 0; i < w.s.size(); ++i) wrong += std::abs(km[i] - b.stiffness[i]) > 1e-12 * b.stiffness[i];
    CHECK(wrong == 0);
    // Newton's third law: the forces sum to zero.
    double sx = 0, sy = 0, sz = 0, scale = 0;
    for (std::size_t i = 0; i < w.s.size(); ++i) {
      sx += fx[i];
      sy += fy[i];
      sz += fz[i];
      scale = std::max(scale, std::abs(fx[i]));
    }
    CHECK(std::abs(sx) <= 1e-10 * scale * static_cast<double>(w.s.size()));
    CHECK(std::abs(sy) <= 1e-10 * scale * static_cast<double>(w.s.size()));
    CHECK(std::abs(sz) <= 1e-10 * scale * static_cast<double>(w.s.size()));
  }
}

TEST_CASE("forces: F = −∇U by finite differences, monodisperse and size ratio 1000") {
  SUBCASE("monodisperse") {
    Setup w(random_state_at(std::vector<double>(500, 1.0), 0.7, 111));
    std::vector<std::size_t> pick;
    for (std::size_t i = 0; i < w.s.size() && pick.size() < 25; ++i)
      if (w.list.count(i) > 0) pick.push_back(i);
    check_finite_differences(w, pick, 1e-7);
  }
  SUBCASE("size ratio 1000: a large sphere with many small neighbours") {
    // 3 large spheres (r = 1) among 3000 tiny ones (r = 1e-3) and 300 of r = 0.05.
    std::vector<double> r(3000, 1e-3);
    r.insert(r.end(), 300, 0.05);
    r.insert(r.end(), 3, 1.0);
    SphereState s = random_state_at(r, 0.5, 112);
    s.scale = 0.12;  // large R = 0.12 in the unit cube, R_i + R_j < 1/2
    Setup w(std::move(s));
    const std::size_t n = w.s.size();
    std::vector<std::size_t> pick = {n - 1, n - 2, n - 3};  // the large ones
    for (std::size_t i = 0; i < n && pick.size() < 15; ++i)
      if (w.list.count(i) > 0) pick.push_back(i);  // tiny ones in contact
    // Overlaps of tiny spheres have σ ~ 1e-4: steps of h = 1e-10 resolve them.
    check_finite_differences(w, pick, 1e-10);
    // The weighted law (the engine's default), weights from 1 down to ~1e-9.
    w.s.contact_radius = 1.0;
    check_finite_differences(w, pick, 1e-10);
  }
}

TEST_CASE("forces: a pair across the periodic boundary, exact values") {
  Setup w(two_spheres({0.01, 0.99}, {0.5, 0.5}, {0.3, 0.3}, {0.02, 0.02}));
  REQUIRE(w.list.pairs() == 1);
  const ForceSums sums = w.forces.compute(w.s, w.list, 1);
  // r = 0.02 through the face, σ = 0.04: δ = 0.5, U = 0.25, |F| = 2δ/σ = 25, pushing sphere 0
  // towards +x (away from its neighbour's image at x = −0.01).
  CHECK(sums.energy == doctest::Approx(0.25).epsilon(1e-12));
  CHECK(sums.max_overlap == doctest::Approx(0.5).epsilon(1e-12));
  CHECK(w.forces.fx()[0] == doctest::Approx(25.0).epsilon(1e-10));
  CHECK(w.forces.fx()[1] == doctest::Approx(-25.0).epsilon(1e-10));
  CHECK(w.forces.fy()[0] == 0.0);
  CHECK(w.forces.fz()[1] == 0.0);
}

TEST_CASE("forces: the weighted law on an unequal pair, exact values") {
  SphereState s = two_spheres({0.5, 0.52}, {0.5, 0.5}, {0.5, 0.5}, {0.01, 0.03});
  s.contact_radius = 0.03;
  Setup w(std::move(s));
  REQUIRE(w.list.pairs() == 1);
  const ForceSums sums = w.forces.compute(w.s, w.list, 1);
  // R* = 0.01·0.03/0.04 = 0.0075, σ = 0.04: w = R*σ²/(2 r_c³) = 1.2e-5/5.4e-5 = 2/9; r = 0.02:
  // δ = 0.5, U = wδ² = 1/18, |F| = 2wδ/σ = 50/9, pushing sphere 0 towards −x; stiffness 2w/σ².
  CHECK(sums.energy == doctest::Approx(1.0 / 18.0).epsilon(1e-12));
  CHECK(sums.max_overlap == doctest::Approx(0.5).epsilon(1e-12));
  CHECK(w.forces.fx()[0] == doctest::Approx(-50.0 / 9.0).epsilon(1e-10));
  CHECK(w.forces.fx()[1] == doctest::Approx(50.0 / 9.0).epsilon(1e-10));
  CHECK(w.forces.stiffness()[0] == doctest::Approx(2.0 * (2.0 / 9.0) / (0.04 * 0.04)).epsilon(1e-12));
  // Two spheres of the reference radius weigh 1: the plain law's values.
  CHECK(pair_weight(0.03, 0.03, inverse_cube(0.03)) == doctest::Approx(1.0).epsilon(1e-15));
  CHECK(pair_weight(0.01, 0.03, 0.0) == 1.0);
}

TEST_CASE("forces: coincident centres and deep overlaps give finite forces (no NaN)") {
  SphereState s;
  s.resize(4);
  s.x = {0.5, 0.5, 0.5, 0.0};
  s.y = {0.5, 0.5, 0.5000001, 0.0};
  s.z = {0.5, 0.5, 0.5, 0.999999999};
  s.radius = {0.1, 0.1, 1e-4, 0.1};
  s.id = {0, 1, 2, 3};
  std::sort(s.radius.begin(), s.radius.end());
  s.scale = 1.0;
  Setup w(s);
  const ForceSums sums = w.forces.compute(w.s, w.list, 1);
  CHECK(std::isfinite(sums.energy));
  CHECK(std::isfinite(sums.pair_force2));
  // r = 0 between coincident centres: δ = 1 − r/σ = 1, the deepest overlap there is
  CHECK(sums.max_overlap == doctest::Approx(1.0));
  CHECK(all_finite(w.forces.fx()));
  CHECK(all_finite(w.forces.fy()));
  CHECK(all_finite(w.forces.fz()));
}

TEST_CASE("forces: thread counts agree, and the same thread count repeats bit for bit") {
  const std::vector<double> r = log_uniform_radii(4000, 1.0, 121);
  Setup w(random_state_at(r, 0.75, 122), 4);
  std::vector<std::vector<double>> fx(5);
  std::vector<double> energy(5);
  // 4 threads, then 2, 1, 4 again: the per-thread buffers must start from zero every time.
  for (int threads : {4, 2, 1, 4, 2}) {
    NeighbourList list(0.2);
    list.build(w.s, w.levels, threads);
    const ForceSums sums = w.forces.compute(w.s, list, threads);
    const ForceSums again = w.forces.compute(w.s, list, threads);
    CHECK(again.energy == sums.energy);
    energy[static_cast<std::size_t>(threads)] = sums.energy;
    if (fx[static_cast<std::size_t>(threads)].empty()) {
      fx[static_cast<std::size_t>(threads)] = w.forces.fx();
    } else {
      CHECK(w.forces.fx() == fx[static_cast<std::size_t>(threads)]);  // bit for bit
    }
  }
  for (int threads : {2, 4}) {
    CHECK(energy[static_cast<std::size_t>(threads)] == doctest::Approx(energy[1]).epsilon(1e-12));
    double worst = 0, scale = 0;
    for (std::size_t i = 0; i < r.size(); ++i) {
      worst = std::max(worst, std::abs(fx[static_cast<std::size_t>(threads)][i] - fx[1][i]));
      scale = std::max(scale, std::abs(fx[1][i]));
    }
    CHECK(worst <= 1e-12 * scale);
  }
}

TEST_CASE("forces: FIRE, a dilute overlapping state relaxes to overlap-free") {
  for (int threads : {1, 2}) {
    CAPTURE(threads);
    std::vector<double> r(600);
    for (std::size_t k = 0; k < r.size(); ++k) r[k] = k % 3 == 0 ? 1.4 : 1.0;
    Engine e(random_state_at(r, 0.45, 131), threads, DevicePlan{});
    const double u0 = brute_energy(e.state()).energy;
    REQUIRE(u0 > 0);
    FireMinimiser fire(e);
    long ticks = 0;
    const RelaxResult res = fire.relax({1e-4, 20000}, [&](const ForceSums& sums, long) { ++ticks; CHECK(std::isfinite(sums.energy)); });
    CHECK(res.outcome == RelaxOutcome::valid);
    CHECK(res.steps > 0);
    CHECK(res.sums.max_overlap <= 1e-4);
    CHECK(ticks >= 1);
    // Independently: brute force over all pairs, and positions stay in the unit cube.
    const SphereState& s = e.state();
    CHECK(brute_energy(s).max_overlap <= 1e-4);
    for (std::size_t i = 0; i < s.size(); ++i) {
      CHECK((s.x[i] >= 0 && s.x[i] < 1 && s.y[i] >= 0 && s.y[i] < 1 && s.z[i] >= 0 && s.z[i] < 1));
    }
  }
}

TEST_CASE("forces: FIRE, far above jamming the relaxation reports jammed, with finite state") {
  Engine e(random_state_at(std::vector<double>(400, 1.0), 0.85, 141), 1, DevicePlan{});
  FireMinimiser fire(e);
  const RelaxResult res = fire.relax({1e-4, 50000});
  CHECK(res.outcome == RelaxOutcome::jammed);
  CHECK(res.sums.max_overlap > 1e-4);
  CHECK(res.steps < 50000);
  // Jammed: a mechanically balanced state with overlaps left, so the energy is well above zero.
  const Brute b = brute_energy(e.state());
  CHECK(b.energy == doctest::Approx(res.sums.energy).epsilon(1e-6));
  CHECK(all_finite(e.state().x));
  CHECK(all_finite(e.state().vx));
}

TEST_CASE("forces: FIRE, step limit and the control callback") {
  SUBCASE("a step limit stops the run") {
    Engine e(random_state_at(std::vector<double>(300, 1.0), 0.6, 151), 1, DevicePlan{});
    FireMinimiser fire(e);
    const RelaxResult res = fire.relax({1e-12, 10});
    CHECK(res.outcome == RelaxOutcome::step_limit);
    CHECK(res.steps == 10);
  }
  SUBCASE("control may grow the spheres and stop the run") {
    Engine e(random_state_at(std::vector<double>(300, 1.0), 0.3, 152), 1, DevicePlan{});
    FireMinimiser fire(e);
    const double scale0 = e.state().scale;
    long calls = 0;
    // Grow by 0.05 % per step for 200 steps (φ 0.3 → 0.4), then stop at the first valid state.
    const auto control = [&](const ForceSums& sums, long step) {
      ++calls;
      if (step >= 200 && sums.max_overlap <= 1e-4) return false;
      if (step < 200) e.state().scale *= 1.0005;
      return true;
    };
    const RelaxResult res = fire.drive(100000, control, [](const ForceSums&, long) {});
    CHECK(res.outcome == RelaxOutcome::valid);
    CHECK(calls == res.steps + 1);
    CHECK(e.state().scale > scale0 * 1.05);
    // The list followed the growth: no contact missed at the final scale.
    CHECK(brute_energy(e.state()).max_overlap <= 1e-4);
    CHECK(res.sums.max_overlap == doctest::Approx(brute_energy(e.state()).max_overlap).epsilon(1e-9));
  }
}

TEST_CASE("forces: a force field reused across lists and states gives a fresh one's forces bit for bit") {
  // 3·4096 + 100 spheres: several blocks of the buffers' bookkeeping (NeighbourList::force_block).
  const std::vector<double> r = log_uniform_radii(3 * 4096 + 100, 0.5, 131);
  const SphereState dense = random_state_at(r, 0.70, 132);
  SphereState dilute = dense;
  dilute.scale = dense.scale * 0.2;  // φ/125: most spheres have no pair at all
  const std::vector<GridLevel> levels = make_levels(dense.radius);
  for (int threads : {2, 3}) {
    ForceField reused;
    for (const SphereState* s : std::vector<const SphereState*>{&dense, &dilute, &dense}) {
      std::vector<GridLevel> lv = levels;
      NeighbourList list(0.2);
      list.build(*s, lv, threads);
      const ForceSums sums = reused.compute(*s, list, threads);
      ForceField fresh;
      const ForceSums expect = fresh.compute(*s, list, threads);
      CHECK(sums.energy == expect.energy);
      CHECK(reused.fx() == fresh.fx());
      CHECK(reused.fy() == fresh.fy());
      CHECK(reused.fz() == fresh.fz());
      CHECK(reused.stiffness() == fresh.stiffness());
      // Against one thread: the same sums in another order.
      ForceField one;
      std::vector<GridLevel> lv1 = levels;
      NeighbourList list1(0.2);
      list1.build(*s, lv1, 1);
      one.compute(*s, list1, 1);
      double worst = 0, scale = 0;
      const std::vector<double> km = reused.stiffness(), km1 = one.stiffness(), fx = reused.fx(), fx1 = one.fx();
      for (std::size_t i = 0; i < r.size(); ++i) {
        worst = std::max(worst, std::abs(km[i] - km1[i]) + std::abs(fx[i] - fx1[i]));
        scale = std::max(scale, std::abs(km1[i]) + std::abs(fx1[i]));
      }
      CHECK(scale > 0);
      CHECK(worst <= 1e-12 * scale);
      // The dilute state: most spheres had forces in the dense state and have none now.
      if (s == &dilute) CHECK(std::count(km.begin(), km.end(), 0.0) > 6000);
    }
  }
}

TEST_CASE("forces: each thread's buffer holds only the blocks its pairs reach, with the same forces") {
  // 80 000 spheres in the engine's spatial order (157 blocks of NeighbourList::force_block). A
  // buffer holds the blocks of other threads' spheres that its thread's pairs reach. Equal
  // spheres: a thread's neighbours lie near its own spheres, except where its slab of the box
  // meets the next one's and, for thread 0, across the periodic boundary: a few blocks each.
  // Size ratio 10: each thread has a slab of every level, so its pairs reach the other
  // threads' spheres at its slabs' edges, a few blocks per level (0.17 n at two threads, 0.36 n
  // at four; 0.56 n and 1.23 n with blocks of 4096, and a single cut of the whole order held
  // 0.44 n and 1.31 n). At 16 threads the slabs are 5000 spheres thin: 0.69 n and 1.40 n.
  const std::size_t n = 80000;
  const std::vector<double> broad = log_uniform_radii(n, 1.0, 150);
  for (const bool equal : {true, false}) {
    CAPTURE(equal);
    SphereState s = random_state_at(equal ? std::vector<double>(n, 1.0) : broad, 0.6, 151);
    std::vector<GridLevel> levels = make_levels(s.radius);
    spatial_order(s, levels, s.scale, 0.2);
    ForceField one;
    NeighbourList list1(0.2);
    list1.build(s, levels, 1);
    one.compute(s, list1, 1);
    CHECK(one.buffered_spheres() == 0);
    CHECK(ForceField::reduced_spheres(list1, n, 1) == 0);
    const auto limits = equal ? std::vector<std::pair<int, double>>{{2, 0.12}, {4, 0.25}, {16, 0.9}} : std::vector<std::pair<int, double>>{{2, 0.25}, {4, 0.5}, {16, 1.8}};
    for (const auto& [threads, most] : limits) {
      NeighbourList list(0.2);
      list.build(s, levels, threads);
      ForceField f;
      f.compute(s, list, threads);
      MESSAGE(threads << " threads: the buffers hold " << f.buffered_spheres() << " spheres (" << threads - 1 << " × " << n << " untrimmed)");
      CHECK(f.buffered_spheres() <= most * static_cast<double>(n));
      // The reduction reads only the blocks within the buffers that the pairs reach.
      const std::size_t reduced = ForceField::reduced_spheres(list, n, threads);
      MESSAGE(threads << " threads: the reduction reads " << reduced << " spheres");
      CHECK(reduced > 0);
      CHECK(reduced <= f.buffered_spheres());
      const std::vector<double> fx = f.fx(), fx1 = one.fx();
      double worst = 0, scale = 0;
      for (std::size_t i = 0; i < n; ++i) {
        worst = std::max(worst, std::abs(fx[i] - fx1[i]));
        scale = std::max(scale, std::abs(fx1[i]));
      }
      CHECK(scale > 0);
      CHECK(worst <= 1e-12 * scale);
    }
  }
}

TEST_CASE("forces: an engine refuses spheres whose radii are not in ascending order") {
  // Its grid levels are ranges of ascending radii: a level's r_min and r_max would be wrong.
  const SphereState sorted = random_state_at({0.01, 0.01, 0.02, 0.02, 0.05, 0.1}, 0.3, 161);  // ascending
  CHECK_NOTHROW(Engine(sorted, 1, DevicePlan{}));
  SphereState s = sorted;
  std::swap(s.radius[3], s.radius[4]);  // 0.05 before 0.02: two levels' radii mixed
  CHECK_THROWS_WITH_AS(Engine(s, 1, DevicePlan{}), doctest::Contains("ascending"), std::invalid_argument);
}

TEST_CASE("forces: on T threads each sphere sums the threads' shares in thread order") {
  // The documented order of the reduction (forces.cpp): thread u's pairs are the rows of its
  // ranges, each summed in list order into its own share p_u, and the force on sphere i of
  // thread o is p_o + ((p_u + p_v) + …), the other threads' shares in thread order, bit for bit.
  const std::vector<double> r = log_uniform_radii(30000, 1.0, 161);
  for (const bool equal : {true, false}) {
    CAPTURE(equal);
    SphereState s = random_state_at(equal ? std::vector<double>(r.size(), 1.0) : r, 0.7, 162);
    s.contact_radius = equal ? 0.0 : s.radius.back();
    std::vector<GridLevel> levels = make_levels(s.radius);
    spatial_order(s, levels, s.scale, 0.2);
    const std::size_t n = s.size();
    const double inv_rc3 = inverse_cube(s.contact_radius);
    for (const int threads : {1, 2, 3, 4}) {
      CAPTURE(threads);
      NeighbourList list(0.2);
      list.build(s, levels, threads);
      ForceField field;
      field.compute(s, list, threads);
      field.compute(s, list, threads);  // the second evaluation: the buffers start from zero again
      std::vector<std::vector<ForceRecord>> shares(static_cast<std::size_t>(threads), std::vector<ForceRecord>(n));
      // Every pair of the list is summed here; the field scatters only the contacts, and the
      // pairs apart (their ±0) must change no bit.
      std::size_t apart = 0;
      for (int t = 0; t < threads; ++t) {
        std::vector<ForceRecord>& share = shares[static_cast<std::size_t>(t)];
        for (const IndexRange& rows : list.ranges(t))
          for (std::size_t i = rows.begin; i < rows.end; ++i)
          for (std::size_t k = list.begin(i); k < list.begin(i + 1); ++k) {
            const auto j = static_cast<std::size_t>(list.neighbours()[k]);
            const PairForce q = overlap_pair(s.x[i] - s.x[j], s.y[i] - s.y[j], s.z[i] - s.z[j], s.scale * (s.radius[i] + s.radius[j]),
                                             pair_weight(s.radius[i], s.radius[j], inv_rc3));
            share[i].fx += q.fx; share[i].fy += q.fy; share[i].fz += q.fz; share[i].km += q.stiffness;
            share[j].fx -= q.fx; share[j].fy -= q.fy; share[j].fz -= q.fz; share[j].km += q.stiffness;
            apart += q.stiffness == 0.0;
          }
      }
      std::vector<ForceRecord> expected(n);
      for (std::size_t i = 0; i < n; ++i) {
        const int o = list.thread_of()[i];
        bool first = true;
        ForceRecord others{};
        for (int u = 0; u < threads; ++u) {
          if (u == o) continue;
          const ForceRecord& p = shares[static_cast<std::size_t>(u)][i];
          if (first) others = p;
          else {
            others.fx += p.fx; others.fy += p.fy; others.fz += p.fz; others.km += p.km;
          }
          first = false;
        }
        expected[i] = shares[static_cast<std::size_t>(o)][i];
        if (!first) {
          expected[i].fx += others.fx; expected[i].fy += others.fy;
          expected[i].fz += others.fz; expected[i].km += others.km;
        }
      }
      std::size_t differ = 0, contacts = 0;
      for (std::size_t i = 0; i < n; ++i) {
        const ForceRecord& a = field.records()[i];
        const ForceRecord& b = expected[i];
        differ += a.fx != b.fx || a.fy != b.fy || a.fz != b.fz || a.km != b.km;
        contacts += b.km > 0;
      }
      CHECK(contacts > n / 2);
      CHECK(apart > list.pairs() / 10);
      CHECK(differ == 0);
    }
  }
}

TEST_CASE("forces: every form of the contacts' compaction this CPU runs gives the same indices") {
  // Blocks of 0 to 520 pairs with no, some and all pairs in contact; −0 counts as apart, as in
  // the scalar test pk != 0. Each vector form is called only where the CPU has its instructions;
  // the build's own choice (compact_contacts) always.
  using Compaction = std::size_t (*)(const double*, std::size_t, std::uint32_t*);
  struct Form {
    const char* name;
    bool runs;
    Compaction compact;
  };
  const std::vector<Form> forms = {
#if defined(RESOS_X86_COMPACTION)
      {"avx2", __builtin_cpu_supports("avx2") && __builtin_cpu_supports("popcnt"), compact_contacts_avx2},
      {"avx512", __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512vl") && __builtin_cpu_supports("popcnt"),
       compact_contacts_avx512},
#endif
      {"this build's", true, compact_contacts}};
  std::mt19937_64 rng(7);
  std::vector<double> pk(520);
  std::vector<std::uint32_t> want(520), got(520);
  int forms_run = 0, blocks = 0;
  for (const double share : {0.0, 0.1, 0.58, 1.0})
    for (std::size_t m = 0; m <= pk.size(); m += (m < 20 ? 1 : 37)) {
      std::uniform_real_distribution<double> u(0.0, 1.0);
      for (std::size_t k = 0; k < m; ++k) pk[k] = u(rng) < share ? 1.0 + u(rng) : (k % 3 == 0 ? -0.0 : 0.0);
      const std::size_t count = compact_contacts_scalar(pk.data(), m, want.data());
      std::size_t expected = 0;
      for (std::size_t k = 0; k < m; ++k) expected += pk[k] != 0.0;
      REQUIRE(count == expected);
      for (std::size_t e = 0; e < count; ++e) REQUIRE(pk[want[e]] != 0.0);
      for (std::size_t e = 1; e < count; ++e) REQUIRE(want[e - 1] < want[e]);
      ++blocks;
      for (const Form& form : forms) {
        if (!form.runs) continue;
        CAPTURE(form.name);
        CAPTURE(m);
        std::fill(got.begin(), got.end(), 0xFFFFFFFFu);
        REQUIRE(form.compact(pk.data(), m, got.data()) == count);
        CHECK(std::equal(want.begin(), want.begin() + static_cast<std::ptrdiff_t>(count), got.begin()));
        CHECK(std::all_of(got.begin() + static_cast<std::ptrdiff_t>(m), got.end(), [](std::uint32_t v) { return v == 0xFFFFFFFFu; }));
        ++forms_run;
      }
    }
  CHECK(blocks > 100);
  MESSAGE("forms run: " << forms_run << " over " << blocks << " blocks");
}
