// The hierarchical grid and Verlet half list (kernels/neighbour_list.hpp) against brute force
// over all pairs, across levels, periodic images and thread counts; and the independent
// overlap check (max_relative_overlap) against brute force.
#include <doctest/doctest.h>
#include <malloc.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <random>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "test_states.hpp"
#include "test_support.hpp"
#include "kernels/neighbour_list.hpp"
#include "kernels/packing.hpp"
#include "kernels/sphere_state.hpp"

using namespace resos::kernels;
using resos_test::log_uniform_radii;
using resos_test::random_state;
using resos_test::random_state_at;
using resos_test::scale_for;

namespace {

using Pair = std::pair<std::int32_t, std::int32_t>;


// Every pair (i < j) whose minimum-image distance is below scale·(r_i + r_j + skin(i, j)), by
// brute force over all pairs.
template <class Skin>
std::set<Pair> brute_pairs_within(const SphereState& s, Skin skin) {
  std::set<Pair> out;
  const std::size_t n = s.size();
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t j = i + 1; j < n; ++j) {
      const double cut = s.scale * (s.radius[i] + s.radius[j] + skin(i, j));
      const double dx = min_image(s.x[i] - s.x[j]), dy = min_image(s.y[i] - s.y[j]), dz = min_image(s.z[i] - s.z[j]);
      if (dx * dx + dy * dy + dz * dz < cut * cut) out.insert({static_cast<std::int32_t>(i), static_cast<std::int32_t>(j)});
    }
  return out;
}

// Contacts only: pairs with r < σ = scale·(r_i + r_j).
std::set<Pair> brute_contacts(const SphereState& s) {
  return brute_pairs_within(s, [](std::size_t, std::size_t) { return 0.0; });
}

// The pairs a fresh list must hold: r < σ_ij + 2κ·scale·r_min,p, with p the level of the smaller
// sphere (the skin of a level pair starts there, header of neighbour_list.hpp) ...
std::set<Pair> brute_required(const SphereState& s, const std::vector<GridLevel>& levels, double kappa) {
  std::vector<double> r_min_of(s.size());
  for (const auto& l : levels)
    for (std::size_t i = l.begin; i < l.end; ++i) r_min_of[i] = l.r_min;
  return brute_pairs_within(s, [&](std::size_t i, std::size_t j) {
    return 2.0 * kappa * (s.radius[i] <= s.radius[j] ? r_min_of[i] : r_min_of[j]);
  });
}

// ... and the pairs it may hold: the skin never exceeds max(2κ·r_min,q, 4κ·r_min,p) ≤ 4κ·R of
// the larger sphere.
std::set<Pair> brute_allowed(const SphereState& s, double kappa) {
  return brute_pairs_within(s, [&](std::size_t i, std::size_t j) { return 4.0 * kappa * std::max(s.radius[i], s.radius[j]); });
}

// The list's pairs as (min, max), checking the layout on the way: offsets, owners, no self
// pair, no pair twice.
std::set<Pair> list_pairs(const NeighbourList& list, std::size_t n) {
  std::set<Pair> out;
  REQUIRE(list.built_for(n));
  REQUIRE(list.offsets().size() == n + 1);
  CHECK(list.offsets().front() == 0);
  CHECK(list.offsets().back() == list.pairs());
  long duplicates = 0, self = 0;
  for (std::size_t i = 0; i < n; ++i) {
    CHECK(list.end(i) >= list.begin(i));
    CHECK(list.count(i) == list.end(i) - list.begin(i));
    for (std::size_t k = list.begin(i); k < list.end(i); ++k) {
      const std::int32_t j = list.neighbours()[k];
      if (j == static_cast<std::int32_t>(i)) ++self;
      const Pair p{std::min<std::int32_t>(static_cast<std::int32_t>(i), j), std::max<std::int32_t>(static_cast<std::int32_t>(i), j)};
      if (!out.insert(p).second) ++duplicates;
    }
  }
  CHECK(duplicates == 0);
  CHECK(self == 0);
  return out;
}

// Pairs of `a` missing from `b`.
std::size_t missing(const std::set<Pair>& a, const std::set<Pair>& b) {
  std::size_t m = 0;
  for (const auto& p : a) m += b.count(p) == 0;
  return m;
}

void check_levels(const std::vector<GridLevel>& levels, const std::vector<double>& sorted_radius) {
  REQUIRE(!levels.empty());
  CHECK(levels.front().begin == 0);
  CHECK(levels.back().end == sorted_radius.size());
  for (std::size_t q = 0; q < levels.size(); ++q) {
    const GridLevel& l = levels[q];
    CHECK(l.end > l.begin);  // empty bands are dropped
    if (q > 0) {
      CHECK(l.begin == levels[q - 1].end);                 // contiguous ranges
      CHECK(l.r_min > levels[q - 1].r_max);                // strictly larger radii upwards
    }
    CHECK(l.r_min == sorted_radius[l.begin]);
    CHECK(l.r_max == sorted_radius[l.end - 1]);
    CHECK(l.r_max <= 2.0 * l.r_min * (1 + 1e-12));       // factor-2 bands
  }
}

// Builds levels and the list for s and compares with brute force.
void compare_with_brute_force(const SphereState& s, double kappa, int threads) {
  std::vector<GridLevel> levels = make_levels(s.radius);
  check_levels(levels, s.radius);
  NeighbourList list(kappa);
  list.build(s, levels, threads);
  const std::set<Pair> found = list_pairs(list, s.size());
  const std::set<Pair> required = brute_required(s, levels, kappa);
  REQUIRE(!required.empty());
  CHECK(missing(brute_contacts(s), found) == 0);     // every contact is listed
  CHECK(missing(required, found) == 0);              // and every pair within the skin
  CHECK(missing(found, brute_allowed(s, kappa)) == 0);  // and nothing beyond the largest skin
  CHECK(found.size() == list.pairs());
}

// Brute-force largest relative overlap (σ − r)/σ over all pairs in a box of edge L.
double brute_max_overlap(const std::vector<double>& x, const std::vector<double>& y, const std::vector<double>& z,
                         const std::vector<double>& d, double L) {
  double worst = -1.0;
  for (std::size_t i = 0; i < d.size(); ++i)
    for (std::size_t j = i + 1; j < d.size(); ++j) {
      double dx = x[i] - x[j], dy = y[i] - y[j], dz = z[i] - z[j];
      dx -= L * std::nearbyint(dx / L);
      dy -= L * std::nearbyint(dy / L);
      dz -= L * std::nearbyint(dz / L);
      const double sigma = 0.5 * (d[i] + d[j]);
      worst = std::max(worst, (sigma - std::sqrt(dx * dx + dy * dy + dz * dz)) / sigma);
    }
  return worst;
}

// n radii, sorted: every `every`-th is `large`, the others uniform in [0.1, 0.2).
std::vector<double> two_sizes(int n, int every, double large, std::uint64_t seed) {
  std::vector<double> r;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int k = 0; k < n; ++k) r.push_back(k % every == 0 ? large : 0.1 * (1.0 + u(rng)));
  std::sort(r.begin(), r.end());
  return r;
}

// The partial-update tests' rounds: every `every`-th sphere (from index `first`) moves by
// `jump`·unit per round, the others jitter by `jitter`·unit (normal per axis, √3 in length).
struct MoverRounds {
  std::size_t every, first;
  double jump, jitter, unit;
  void move(SphereState& s, std::mt19937_64& rng) const {
    std::normal_distribution<double> g(0.0, 1.0);
    for (std::size_t i = 0; i < s.size(); ++i) {
      const double a = (i % every == first ? jump / std::sqrt(3.0) : jitter) * unit;
      s.x[i] += a * g(rng); s.y[i] += a * g(rng); s.z[i] += a * g(rng);
      s.x[i] -= std::floor(s.x[i]); s.y[i] -= std::floor(s.y[i]); s.z[i] -= std::floor(s.z[i]);
    }
  }
  // Each level's largest displacement since the list's reference positions.
  static std::vector<double> displacement(const SphereState& s, const std::vector<GridLevel>& levels, const NeighbourList& list) {
    std::vector<double> disp(levels.size(), 0.0);
    for (std::size_t q = 0; q < levels.size(); ++q)
      for (std::size_t i = levels[q].begin; i < levels[q].end; ++i)
        disp[q] = std::max(disp[q], std::sqrt(displacement2_sphere(i, s.x.data(), s.y.data(), s.z.data(), list.x_ref().data(),
                                                                   list.y_ref().data(), list.z_ref().data())));
    return disp;
  }
};

}  // namespace

TEST_CASE("grid: levels are factor-2 bands, contiguous, empty bands dropped") {
  SUBCASE("monodisperse: one level") {
    const std::vector<double> r(50, 0.5);
    const auto levels = make_levels(r);
    REQUIRE(levels.size() == 1);
    check_levels(levels, r);
  }
  SUBCASE("nearly monodisperse: one level") {
    std::vector<double> r;
    for (int k = 0; k < 100; ++k) r.push_back(0.5 * (1.0 + 1e-12 * k));
    const auto levels = make_levels(r);
    CHECK(levels.size() == 1);
    check_levels(levels, r);
  }
  SUBCASE("size ratio 1000 with a gap: only the occupied bands") {
    // 10 tiny (r = 1e-3), 10 large (r = 1): the bands between are empty.
    std::vector<double> r(10, 1e-3);
    r.insert(r.end(), 10, 1.0);
    const auto levels = make_levels(r);
    REQUIRE(levels.size() == 2);
    check_levels(levels, r);
    CHECK(levels[0].end == 10);
  }
  SUBCASE("log-uniform over three decades: ~10 levels") {
    std::vector<double> r = log_uniform_radii(2000, 3.0, 5);
    std::sort(r.begin(), r.end());
    const auto levels = make_levels(r);
    check_levels(levels, r);
    // log2(1000) ≈ 9.97: 10 or 11 bands, all occupied with 2000 log-uniform radii.
    CHECK(levels.size() >= 10);
    CHECK(levels.size() <= 11);
  }
  SUBCASE("no radii: no levels") { CHECK(make_levels({}).empty()); }
}

TEST_CASE("grid: every pair within the cutoff found, monodisperse, against brute force") {
  std::vector<double> r(1500, 1.0);
  for (double phi : {0.05, 0.4, 0.65}) {
    CAPTURE(phi);
    const SphereState s = random_state(r, scale_for(r, phi), 11);
    compare_with_brute_force(s, 0.2, 1);
  }
}

TEST_CASE("grid: every pair found across levels, size ratio 1000, against brute force") {
  // Radii log-uniform over three decades (about 10 levels), plus a few large spheres.
  std::vector<double> r;
  std::mt19937_64 rng(21);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int k = 0; k < 1500; ++k) r.push_back(1e-3 * std::pow(10.0, 2.0 * u(rng)));  // 1e-3 .. 1e-1
  for (int k = 0; k < 6; ++k) r.push_back(1.0);
  // Large spheres R = 0.15 in the unit cube (R_i + R_j = 0.3 < 1/2): their level has 2 or 3
  // cells per dimension, the stencil must not visit a cell twice.
  const double scale = 0.15;
  for (double kappa : {0.0, 0.2, 0.5}) {
    CAPTURE(kappa);
    const SphereState s = random_state(r, scale, 22);
    compare_with_brute_force(s, kappa, 1);
  }
  const SphereState s = random_state(r, scale, 23);
  CHECK(make_levels(s.radius).size() >= 8);
  // The state compared above (seed 22, κ = 0.2) uses both search sides: some pairs of levels
  // are searched from the smaller spheres, some from the larger.
  const SphereState compared = random_state(r, scale, 22);
  std::vector<GridLevel> levels = make_levels(compared.radius);
  NeighbourList list(0.2);
  list.build(compared, levels, 1);
  int from_larger = 0, from_smaller = 0;
  for (std::size_t p = 0; p < levels.size(); ++p)
    for (std::size_t q = p + 1; q < levels.size(); ++q) (list.found_from_larger(p, q) ? from_larger : from_smaller) += 1;
  CHECK(from_larger > 0);
  CHECK(from_smaller > 0);
}

TEST_CASE("grid: one large sphere among many small, and levels with 1 and 2 cells") {
  std::vector<double> r(1200, 0.01);
  r.push_back(0.4);  // R = 0.4·scale: the largest level has one cell
  for (double scale : {1.0, 0.9, 0.6}) {
    CAPTURE(scale);
    const SphereState s = random_state(r, scale, 31);
    compare_with_brute_force(s, 0.2, 1);
    std::vector<GridLevel> levels = make_levels(s.radius);
    NeighbourList list(0.2);
    list.build(s, levels, 1);
    CHECK(levels.back().cells <= 2);
    // One sphere searching the small level's grid costs less than 1200 searching its cell.
    CHECK(list.found_from_larger(0, levels.size() - 1));
  }
  // Two large ones with R_i + R_j just below 1/2 (d_max/L ≈ 0.49): 1 cell per dimension.
  std::vector<double> r2(800, 0.01);
  r2.push_back(0.2495);
  r2.push_back(0.2495);
  const SphereState s = random_state(r2, 1.0, 32);
  compare_with_brute_force(s, 0.2, 1);
}

TEST_CASE("grid: pairs across box faces, edges and corners (periodic images)") {
  // Spheres placed right at the faces of the unit cube; their partners are across the boundary.
  SphereState s;
  const std::vector<std::array<double, 3>> at = {
      {0.001, 0.5, 0.5},   {0.999, 0.5, 0.5},     // across x
      {0.3, 0.0, 0.3},     {0.3, 0.9995, 0.3},    // across y (one exactly at 0)
      {0.7, 0.7, 0.002},   {0.7, 0.7, 0.997},     // across z
      {0.001, 0.001, 0.001}, {0.999, 0.999, 0.999}, // across the corner (all three images)
      {0.0, 0.999, 0.5},   {0.9995, 0.0005, 0.5},  // across an edge (x and y)
      {0.5, 0.2, 0.2},                               // isolated
  };
  s.resize(at.size());
  for (std::size_t i = 0; i < at.size(); ++i) {
    s.x[i] = at[i][0];
    s.y[i] = at[i][1];
    s.z[i] = at[i][2];
    s.radius[i] = 0.01;
    s.id[i] = static_cast<std::int32_t>(i);
  }
  s.scale = 1.0;
  std::vector<GridLevel> levels = make_levels(s.radius);
  NeighbourList list(0.2);
  list.build(s, levels, 1);
  const std::set<Pair> found = list_pairs(list, s.size());
  const std::set<Pair> expected = {{0, 1}, {2, 3}, {4, 5}, {6, 7}, {8, 9}};
  CHECK(found == expected);
  CHECK(brute_contacts(s) == expected);

  // The same with a fine grid (many cells per dimension): 3000 small spheres added in the middle.
  SphereState big;
  big.resize(s.size() + 3000);
  std::mt19937_64 rng(41);
  std::uniform_real_distribution<double> u(0.3, 0.7);
  for (std::size_t i = 0; i < big.size(); ++i) {
    const bool old = i < s.size();
    big.x[i] = old ? s.x[i] : u(rng);
    big.y[i] = old ? s.y[i] : u(rng);
    big.z[i] = old ? s.z[i] : u(rng);
    big.radius[i] = 0.01;
    big.id[i] = static_cast<std::int32_t>(i);
  }
  big.scale = 1.0;
  std::vector<GridLevel> fine = make_levels(big.radius);
  NeighbourList list2(0.2);
  list2.build(big, fine, 2);
  CHECK(fine.front().cells >= 10);
  const std::set<Pair> found2 = list_pairs(list2, big.size());
  for (const auto& p : expected) CHECK(found2.count(p) == 1);
  CHECK(missing(brute_required(big, fine, 0.2), found2) == 0);
  CHECK(missing(found2, brute_allowed(big, 0.2)) == 0);
}

TEST_CASE("grid: 1, 2 and 4 threads give the same list") {
  const std::vector<double> r = log_uniform_radii(3000, 1.5, 51);
  const SphereState s = random_state(r, scale_for(r, 0.6), 52);
  std::vector<std::size_t> offsets;
  std::vector<std::int32_t> neighbours;
  for (int threads : {1, 2, 4}) {
    CAPTURE(threads);
    std::vector<GridLevel> levels = make_levels(s.radius);
    NeighbourList list(0.2);
    list.build(s, levels, threads);
    // Each level is cut into one range per thread, in thread order, and thread_of says whose.
    REQUIRE(list.threads() == threads);
    for (std::size_t q = 0; q < levels.size(); ++q) {
      std::size_t at = levels[q].begin;
      for (int t = 0; t < threads; ++t) {
        REQUIRE(list.ranges(t).size() == levels.size());
        const IndexRange r = list.ranges(t)[q];
        CHECK(r.begin == at);
        CHECK(r.end >= r.begin);
        for (std::size_t i = r.begin; i < r.end; ++i) CHECK(list.thread_of()[i] == t);
        at = r.end;
      }
      CHECK(at == levels[q].end);
    }
    std::vector<std::int32_t> nb(list.neighbours(), list.neighbours() + list.pairs());
    if (threads == 1) {
      offsets = list.offsets();
      neighbours = nb;
      CHECK(missing(brute_required(s, levels, 0.2), list_pairs(list, s.size())) == 0);
    } else {
      CHECK(list.offsets() == offsets);
      CHECK(nb == neighbours);
    }
  }
}

TEST_CASE("grid: a dense level is binned the same on 1, 2 and 3 threads, each cell's members ascending") {
  // 40 000 equal spheres (above the size from which bin_level uses every thread), about 2 per cell.
  const std::vector<double> r(40000, 1.0);
  const SphereState s = random_state(r, scale_for(r, 0.6), 57);
  std::vector<GridLevel> levels = make_levels(s.radius);
  REQUIRE(levels.size() == 1);
  GridLevel one = levels[0];
  bin_level(s, one, s.scale, 0.4, 1);
  const int m = one.cells;
  REQUIRE(static_cast<std::size_t>(m) * m * m <= s.size());
  REQUIRE(one.cell_start.back() == static_cast<std::int32_t>(s.size()));
  for (std::size_t c = 0; c + 1 < one.cell_start.size(); ++c)
    for (std::int32_t k = one.cell_start[c]; k < one.cell_start[c + 1]; ++k) {
      const auto i = static_cast<std::size_t>(one.members[static_cast<std::size_t>(k)]);
      CHECK(static_cast<std::size_t>((cell_of(s.x[i], m) * m + cell_of(s.y[i], m)) * m + cell_of(s.z[i], m)) == c);
      if (k > one.cell_start[c]) CHECK(one.members[static_cast<std::size_t>(k) - 1] < one.members[static_cast<std::size_t>(k)]);
    }
  for (int threads : {2, 3}) {
    CAPTURE(threads);
    GridLevel many = levels[0];
    bin_level(s, many, s.scale, 0.4, threads);
    CHECK(many.cells == one.cells);
    CHECK(many.cell_start == one.cell_start);
    CHECK(many.members == one.members);
  }
}

TEST_CASE("grid: no contact is missed while needs_rebuild says the list is good") {
  // Move spheres by random displacements of growing size and grow the radii; whenever the
  // rebuild rule says the list is still good, every contact (r < σ) must be in it.
  std::vector<double> r;
  std::mt19937_64 rng(61);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int k = 0; k < 1200; ++k) r.push_back(k % 5 == 0 ? 0.4 : 0.1 * (1.0 + u(rng)));
  const double scale0 = scale_for(r, 0.55);
  const SphereState s0 = random_state(r, scale0, 62);
  std::vector<GridLevel> levels = make_levels(s0.radius);
  NeighbourList list(0.2);
  list.build(s0, levels, 1);
  const std::set<Pair> listed = list_pairs(list, s0.size());
  int kept = 0, rebuilt = 0;
  std::normal_distribution<double> g(0.0, 1.0);
  for (double amplitude : {0.0, 1e-4, 3e-4, 1e-3, 3e-3, 1e-2}) {
    for (double growth : {0.0, 0.002, 0.01}) {
      SphereState s = s0;
      s.scale = scale0 * (1.0 + growth);
      std::vector<double> disp(levels.size(), 0.0);
      for (std::size_t q = 0; q < levels.size(); ++q)
        for (std::size_t i = levels[q].begin; i < levels[q].end; ++i) {
          // Displacement ∝ the sphere's radius, so small spheres move less in absolute terms.
          const double a = amplitude * s.radius[i] * scale0 / 0.05;
          const double dx = a * g(rng), dy = a * g(rng), dz = a * g(rng);
          s.x[i] += dx;
          s.y[i] += dy;
          s.z[i] += dz;
          s.x[i] -= std::floor(s.x[i]);  // back into [0, 1)
          s.y[i] -= std::floor(s.y[i]);
          s.z[i] -= std::floor(s.z[i]);
          disp[q] = std::max(disp[q], std::sqrt(dx * dx + dy * dy + dz * dz));
        }
      CAPTURE(amplitude);
      CAPTURE(growth);
      if (list.needs_rebuild(disp, s.scale, levels)) {
        ++rebuilt;
      } else {
        ++kept;
        CHECK(missing(brute_contacts(s), listed) == 0);
      }
    }
  }
  CHECK(kept >= 3);     // the rule does keep the list for small moves
  CHECK(rebuilt >= 3);  // and asks for a rebuild for large ones
  // Displacements at the skin itself must trigger a rebuild.
  std::vector<double> at_skin(levels.size(), 0.0);
  at_skin[0] = 0.2 * scale0 * levels[0].r_min;  // D_0 + D_0 = 2κ·scale·r_min,0
  CHECK(list.needs_rebuild(at_skin, scale0, levels));
  CHECK_FALSE(list.needs_rebuild(std::vector<double>(levels.size(), 0.0), scale0, levels));
}

TEST_CASE("grid: a sparse level's skin widens to its spheres' speed, missing no contact") {
  // 200 small rattlers (r = 0.002) drift 2 of their radii per step through 800 large spheres
  // (r = 0.1, ratio 50). With skins capped at a few small radii the list would be rebuilt every
  // step; widened to the speed seen (the small level is sparse), it lasts several steps.
  std::vector<double> r;
  std::mt19937_64 rng(63);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int k = 0; k < 1000; ++k) r.push_back(k < 200 ? 0.002 * (1.0 + 0.5 * u(rng)) : 0.1 * (1.0 + 0.5 * u(rng)));
  std::sort(r.begin(), r.end());
  const double scale = scale_for(r, 0.3);
  SphereState s = random_state(r, scale, 64);
  std::vector<GridLevel> levels = make_levels(s.radius);
  REQUIRE(levels.size() >= 2);
  NeighbourList list(0.2);
  list.build(s, levels, 1);
  const std::size_t pairs_before = list.pairs();
  std::vector<double> ref_x = s.x, ref_y = s.y, ref_z = s.z;
  const double step = 2.0 * 0.002 * scale;
  int steps = 0, builds = 0, checked = 0;
  for (; steps < 120; ++steps) {
    for (std::size_t i = levels[0].begin; i < levels[0].end; ++i) {
      s.x[i] = s.x[i] + step - std::floor(s.x[i] + step);
      s.y[i] = s.y[i] + 0.5 * step - std::floor(s.y[i] + 0.5 * step);
    }
    std::vector<double> disp(levels.size(), 0.0);
    for (std::size_t q = 0; q < levels.size(); ++q)
      for (std::size_t i = levels[q].begin; i < levels[q].end; ++i) {
        const double dx = min_image(s.x[i] - ref_x[i]), dy = min_image(s.y[i] - ref_y[i]), dz = min_image(s.z[i] - ref_z[i]);
        disp[q] = std::max(disp[q], std::sqrt(dx * dx + dy * dy + dz * dz));
      }
    if (list.needs_rebuild(disp, s.scale, levels)) {
      list.build(s, levels, 1);
      ref_x = s.x; ref_y = s.y; ref_z = s.z;
      ++builds;
    } else if (steps % 4 == 0) {
      ++checked;
      CHECK(missing(brute_contacts(s), list_pairs(list, s.size())) == 0);
    }
  }
  CHECK(checked >= 5);
  CHECK(builds <= steps / 4);  // every step without widening
  // The wider skin of the sparse pair adds a fraction of an entry per small sphere.
  CHECK(list.pairs() <= pairs_before + 200);
}

TEST_CASE("grid: partial updates of the movers keep every contact, each pair once in the lower row") {
  // Every 150th sphere jumps 0.3 of the smallest radius per round (beyond its share of the
  // skin), the others jitter by 0.01 of it: the trips are the movers', and update_movers
  // replaces their pairs until the others' drift calls for a full build.
  const std::vector<double> r = two_sizes(1500, 5, 0.4, 65);
  std::mt19937_64 rng(165);
  const double scale = scale_for(r, 0.55);
  SphereState s = random_state(r, scale, 66);
  std::vector<GridLevel> levels = make_levels(s.radius);
  NeighbourList list(0.2);
  CHECK_FALSE(list.update_movers(s, levels, 1));  // off by default
  list.set_mover_share(0.25);
  list.build(s, levels, 2);
  const MoverRounds rounds{150, 7, 0.3, 0.01, scale * levels[0].r_min};
  int updates = 0, builds = 0, checks = 0;
  for (int round = 0; round < 40; ++round) {
    rounds.move(s, rng);
    const std::vector<double> disp = MoverRounds::displacement(s, levels, list);
    CAPTURE(round);
    if (list.needs_rebuild(disp, s.scale, levels)) {
      if (list.update_movers(s, levels, 2)) ++updates;
      else list.build(s, levels, 2), ++builds;
    }
    const std::set<Pair> listed = list_pairs(list, s.size());  // no self pair, none twice
    CHECK(missing(brute_contacts(s), listed) == 0);
    for (std::size_t i = 0; i < s.size(); ++i)
      for (std::size_t k = list.begin(i); k < list.end(i); ++k) CHECK(static_cast<std::size_t>(list.neighbours()[k]) > i);
    ++checks;
  }
  CHECK(updates >= 5);
  CHECK(builds >= 1);
  CHECK(list.updates() == updates);
}

TEST_CASE("grid: partial updates give the same list, entry for entry, on 1, 2 and 3 threads") {
  // 5000 spheres (ten chunks of the build's and the update's schedule); every 150th moves 0.3 of
  // the smallest radius per round, the rest jitter. Each thread count runs the same rounds; the
  // offsets and the neighbours must agree to the entry after every round (the updates' chunks
  // are joined in order, the movers collected per thread in index order).
  const std::vector<double> r = two_sizes(5000, 7, 0.3, 91);
  const double scale = scale_for(r, 0.5);
  const SphereState start = random_state(r, scale, 92);
  using Snapshot = std::pair<std::vector<std::size_t>, std::vector<std::int32_t>>;
  const auto run = [&](int threads, long& updates) {
    SphereState s = start;
    std::vector<GridLevel> levels = make_levels(s.radius);
    NeighbourList list(0.2);
    list.set_mover_share(0.25);
    list.build(s, levels, threads);
    std::mt19937_64 kick(93);
    const MoverRounds rounds{150, 3, 0.3, 0.005, scale * levels[0].r_min};
    std::vector<Snapshot> out;
    for (int round = 0; round < 30; ++round) {
      rounds.move(s, kick);
      const std::vector<double> disp = MoverRounds::displacement(s, levels, list);
      if (list.needs_rebuild(disp, s.scale, levels) && !list.update_movers(s, levels, threads)) list.build(s, levels, threads);
      out.emplace_back(list.offsets(), std::vector<std::int32_t>(list.neighbours(), list.neighbours() + list.pairs()));
    }
    updates = list.updates();
    return out;
  };
  long updates1 = 0;
  const std::vector<Snapshot> one = run(1, updates1);
  CHECK(updates1 >= 5);
  for (int threads : {2, 3}) {
    CAPTURE(threads);
    long updates = 0;
    const std::vector<Snapshot> many = run(threads, updates);
    CHECK(updates == updates1);
    REQUIRE(many.size() == one.size());
    for (std::size_t k = 0; k < one.size(); ++k) {
      CAPTURE(k);
      CHECK(many[k].first == one[k].first);
      CHECK(many[k].second == one[k].second);
    }
  }
}

TEST_CASE("grid: the independent overlap check agrees with brute force") {
  std::mt19937_64 rng(71);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  auto random_positions = [&](std::size_t n, double L, std::vector<double>& x, std::vector<double>& y, std::vector<double>& z) {
    x.resize(n); y.resize(n); z.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
      x[i] = L * u(rng);
      y[i] = L * u(rng);
      z[i] = L * u(rng);
    }
  };
  auto box_for = [](const std::vector<double>& d, double phi) {
    double v = 0;
    for (double di : d) v += M_PI / 6 * di * di * di;
    return std::cbrt(v / phi);
  };
  std::vector<double> x, y, z;

  SUBCASE("small N (brute-force path), random overlaps") {
    std::vector<double> d(500);
    for (auto& di : d) di = 0.5 + u(rng);
    const double L = box_for(d, 0.3);
    random_positions(d.size(), L, x, y, z);
    const double b = brute_max_overlap(x, y, z, d, L);
    REQUIRE(b > 0);
    CHECK(max_relative_overlap(x, y, z, d, L) == doctest::Approx(b).epsilon(1e-12));
  }
  SUBCASE("N > 4000 (cell-grid path), overlaps across the box faces") {
    // 6000 spheres d = 1 on a jittered cubic lattice of spacing 1.5 (19 per edge): no overlap.
    const std::size_t n = 6000;
    const double L = 19 * 1.5;
    std::vector<double> d(n, 1.0);
    std::uniform_real_distribution<double> jitter(-0.2, 0.2);
    for (std::size_t i = 0; i < n; ++i) {
      x.push_back((static_cast<double>(i % 19) + 0.5) * 1.5 + jitter(rng));
      y.push_back((static_cast<double>((i / 19) % 19) + 0.5) * 1.5 + jitter(rng));
      z.push_back((static_cast<double>(i / 361) + 0.5) * 1.5 + jitter(rng));
    }
    CHECK(brute_max_overlap(x, y, z, d, L) <= 0);
    CHECK(max_relative_overlap(x, y, z, d, L) <= 0);
    // Plant an overlap of 0.3 across the corner: 0.7 apart through all three faces.
    const double s = 0.7 / std::sqrt(3.0) / 2;
    x[0] = s; y[0] = s; z[0] = s;
    x[1] = L - s; y[1] = L - s; z[1] = L - s;
    const double planted = brute_max_overlap(x, y, z, d, L);
    CHECK(planted == doctest::Approx(0.3).epsilon(1e-9));
    CHECK(max_relative_overlap(x, y, z, d, L) == doctest::Approx(planted).epsilon(1e-12));
    // Positions outside [0, L) (an image) give the same answer.
    x[1] -= L;
    y[5] += 3 * L;
    CHECK(max_relative_overlap(x, y, z, d, L) == doctest::Approx(planted).epsilon(1e-9));
    // Random positions with many overlaps.
    for (std::size_t i = 0; i < n; ++i) {
      x[i] = L * u(rng);
      y[i] = L * u(rng);
      z[i] = L * u(rng);
    }
    const double b = brute_max_overlap(x, y, z, d, L);
    REQUIRE(b > 0);
    CHECK(max_relative_overlap(x, y, z, d, L) == doctest::Approx(b).epsilon(1e-12));
  }
  SUBCASE("N > 14000 with a wide size range (large spheres checked against all)") {
    const std::size_t n = 15000;
    std::vector<double> d(n);
    for (std::size_t i = 0; i < n; ++i) d[i] = i < 20 ? 5.0 : 0.2 + 0.8 * u(rng);
    const double L = box_for(d, 0.05);
    random_positions(n, L, x, y, z);
    // Random positions: the worst pairs are small spheres deep inside large ones.
    const double b = brute_max_overlap(x, y, z, d, L);
    REQUIRE(b > 0.5);
    CHECK(max_relative_overlap(x, y, z, d, L) == doctest::Approx(b).epsilon(1e-12));
    // Only large-small pairs overlap once the small spheres are on a lattice far apart: the
    // answer comes from the large spheres' pass. Large sphere 0 and small sphere 100 across the x
    // face, r = 1.8 = 0.6 σ with σ = (5 + 1)/2: overlap 0.4.
    for (std::size_t i = 20; i < n; ++i) {
      d[i] = 0.5;
      x[i] = (static_cast<double>(i % 25) + 0.5) * L / 25;
      y[i] = (static_cast<double>((i / 25) % 25) + 0.5) * L / 25;
      z[i] = (static_cast<double>(i / 625) + 0.5) * L / 25;
    }
    for (std::size_t i = 0; i < 20; ++i) d[i] = 1e-3;  // shrink all large ones but sphere 0
    d[0] = 5.0;
    d[100] = 1.0;
    x[0] = 0.5; y[0] = 0.5 * L; z[0] = 0.5 * L;
    x[100] = L - 1.3; y[100] = 0.5 * L; z[100] = 0.5 * L;
    const double planted = brute_max_overlap(x, y, z, d, L);
    CHECK(planted >= 0.4 - 1e-9);
    CHECK(max_relative_overlap(x, y, z, d, L) == doctest::Approx(planted).epsilon(1e-12));
  }
  SUBCASE("N > 4000 over size ratio 1000 (six bands of the grid path)") {
    // Number ∝ 1/d over 1..1000 and a dilute box: overlaps between every pair of bands.
    const std::size_t n = 6000;
    std::vector<double> d(n);
    for (auto& di : d) di = std::pow(1000.0, u(rng));
    const double L = box_for(d, 0.02);
    random_positions(n, L, x, y, z);
    const double b = brute_max_overlap(x, y, z, d, L);
    REQUIRE(b > 0.5);
    CHECK(max_relative_overlap(x, y, z, d, L) == doctest::Approx(b).epsilon(1e-12));
    // Only one pair overlaps once every sphere is shrunk to a point but two: the smallest-band
    // sphere and the largest, across the y face (their band grids are different).
    std::vector<double> tiny(n, 1e-9);
    const std::size_t big = static_cast<std::size_t>(std::max_element(d.begin(), d.end()) - d.begin());
    const std::size_t small = static_cast<std::size_t>(std::min_element(d.begin(), d.end()) - d.begin());
    tiny[big] = d[big];
    tiny[small] = d[small];
    x[small] = x[big]; z[small] = z[big];
    y[big] = 0.1 * d[big]; y[small] = L - 0.3 * d[big];  // 0.4 d_big apart through the face
    const double planted = brute_max_overlap(x, y, z, tiny, L);
    REQUIRE(planted > 0.1);
    CHECK(max_relative_overlap(x, y, z, tiny, L) == doctest::Approx(planted).epsilon(1e-12));
  }
  SUBCASE("no overlap: the result is not positive") {
    // A simple cubic lattice of 5³ spheres, d = 0.9 of the spacing.
    std::vector<double> d;
    for (int a = 0; a < 5; ++a)
      for (int b = 0; b < 5; ++b)
        for (int c = 0; c < 5; ++c) {
          x.push_back(a + 0.5);
          y.push_back(b + 0.5);
          z.push_back(c + 0.5);
          d.push_back(0.9);
        }
    const double v = max_relative_overlap(x, y, z, d, 5.0);
    CHECK(v <= 0);
    CHECK(v == doctest::Approx(-1.0 / 9.0).epsilon(1e-9));  // nearest neighbours 1 apart: (0.9 − 1)/0.9
  }
}

namespace {

// The process's peak resident memory (VmHWM, bytes) since the last reset_peak_resident().
double peak_resident_bytes() {
  std::ifstream status("/proc/self/status");
  std::string line;
  while (std::getline(status, line))
    if (line.rfind("VmHWM:", 0) == 0) return 1024.0 * std::stod(line.substr(6));
  return 0;
}

// Frees the allocator's unused pages, then sets the peak to the current resident memory
// (Linux: "5" written to /proc/self/clear_refs). False where the kernel does not allow it.
bool reset_peak_resident() {
  malloc_trim(0);
  std::ofstream clear("/proc/self/clear_refs");
  clear << "5";
  clear.close();
  return !clear.fail();
}

}  // namespace

// A build appends each chunk of rows to the list as it finishes, instead of holding every
// chunk's list until a join copies them all: the pairs are in memory about once at the build's
// peak, not twice (bench/README.md, "One list at a build"). The build's other arrays are
// counted in full: offsets 8 B, levels 4 B, reference positions 12 B and cell members 4 B a
// sphere. A partial update then rewrites the list in place, adding no second copy.
TEST_CASE("grid: a build's and a partial update's peak memory hold the pairs once" * doctest::skip(resos_test::sanitize_build)) {
  const std::size_t n = 200000;
  const std::vector<double> r(n, 1.0);
  SphereState s = random_state_at(r, 0.6, 81);
  std::vector<GridLevel> levels = make_levels(s.radius);
  spatial_order(s, levels, s.scale, 0.4);  // the engine's order: rows of about equal length
  NeighbourList list(0.4);
  if (!reset_peak_resident()) {
    MESSAGE("/proc/self/clear_refs not writable: the peak is not measured");
    return;
  }
  const double before = peak_resident_bytes();
  list.build(s, levels, 2);
  const double peak = peak_resident_bytes() - before;
  const double pairs = 4.0 * static_cast<double>(list.pairs());
  const double cells = std::pow(static_cast<double>(levels[0].cells), 3);
  const double others = 28.0 * static_cast<double>(n) + 4.0 * cells;
  MESSAGE("build's peak +" << peak / 1e6 << " MB: pairs " << pairs / 1e6 << " MB, other arrays " << others / 1e6 << " MB");
  CHECK(list.pairs() > 6 * n);  // the skin of 0.4 gives about 6.6 pairs a sphere
  CHECK(peak < others + 1.25 * pairs + 1e6);  // joined from chunk lists: +17.9 MB

  // Every 300th sphere jumps about half a radius (movers: 0.33 %, allowance 0.2 radii), the
  // others stay: the update's own arrays (mover flags, the grids' counts, the new pairs) are
  // small beside the pairs.
  list.set_mover_share(0.25);
  std::mt19937_64 kick(82);
  const MoverRounds jump{300, 7, 0.6, 0.0, s.scale * levels[0].r_min};
  jump.move(s, kick);
  REQUIRE(reset_peak_resident());
  const double before_update = peak_resident_bytes();
  REQUIRE(list.update_movers(s, levels, 2));
  const double update_peak = peak_resident_bytes() - before_update;
  MESSAGE("partial update's peak +" << update_peak / 1e6 << " MB");
  CHECK(update_peak < 0.25 * pairs + 1e6);  // through per-chunk lists: the pairs once more
}

TEST_CASE("grid: each thread's slab of every level keeps most of a broad sample's pairs on one thread") {
  // Size ratio 10 (log-uniform, so the larger levels are well filled) in the engine's spatial
  // order. Each thread owns a range of every level, about the same slab of the box in each:
  // a pair reaches another thread's sphere only near a slab's edge. A single cut of the whole
  // order gave the larger spheres, at its end, to the last thread (69 % of thread 0's pairs
  // reached them in the wide example; docs/engine.md, "Forces").
  const std::vector<double> r = log_uniform_radii(80000, 1.0, 181);
  SphereState s = resos_test::random_state_at(r, 0.6, 182);
  std::vector<GridLevel> levels = make_levels(s.radius);
  REQUIRE(levels.size() >= 4);
  spatial_order(s, levels, s.scale, 0.2);
  for (const int threads : {2, 4}) {
    CAPTURE(threads);
    NeighbourList list(0.2);
    list.build(s, levels, threads);
    std::size_t pairs = 0, crossing = 0;
    for (int t = 0; t < threads; ++t)
      for (const IndexRange& rows : list.ranges(t))
        for (std::size_t k = list.begin(rows.begin); k < list.begin(rows.end); ++k) {
          ++pairs;
          crossing += list.thread_of()[static_cast<std::size_t>(list.neighbours()[k])] != t;
        }
    CHECK(pairs == list.pairs());
    MESSAGE(threads << " threads: " << crossing << " of " << pairs << " pairs reach another thread's sphere");
    CHECK(static_cast<double>(crossing) < 0.1 * static_cast<double>(pairs) * (threads / 2.0));  // 2.7 % and 6.7 % measured
  }
}
