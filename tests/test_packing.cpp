// The jamming protocol (kernels/packing.hpp): properties of finished packings checked by brute
// force, reproducibility, early stop, bad samples, and numerical stress cases (docs/engine.md; data/validation/README.md).
#include <doctest/doctest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <numeric>
#include <random>
#include <set>
#include <string>
#include <vector>

#include "kernels/packing.hpp"
#include "test_support.hpp"

using namespace resos::kernels;

namespace {

// Largest relative overlap (R_i + R_j − r_ij)/(R_i + R_j) over all pairs, minimum image.
double brute_max_overlap(const Packing& p, const std::vector<double>& d) {
  const double L = p.box_length;
  double worst = -1.0;
  for (std::size_t i = 0; i < d.size(); ++i)
    for (std::size_t j = i + 1; j < d.size(); ++j) {
      double dx = p.x[i] - p.x[j], dy = p.y[i] - p.y[j], dz = p.z[i] - p.z[j];
      dx -= L * std::nearbyint(dx / L);
      dy -= L * std::nearbyint(dy / L);
      dz -= L * std::nearbyint(dz / L);
      const double sigma = 0.5 * (d[i] + d[j]);
      worst = std::max(worst, 1.0 - std::sqrt(dx * dx + dy * dy + dz * dz) / sigma);
    }
  return worst;
}

// φ = Σ π/6 d³ / L³, recomputed from the sample and the returned box.
double recomputed_density(const Packing& p, const std::vector<double>& d) {
  double v = 0;
  for (double di : d) v += M_PI / 6.0 * di * di * di;
  return v / (p.box_length * p.box_length * p.box_length);
}

bool finite(const std::vector<double>& v) {
  return std::all_of(v.begin(), v.end(), [](double a) { return std::isfinite(a); });
}

// What every finished packing must satisfy: finite numbers, centres in [0, L), no overlap above
// the tolerance by brute force, the reported overlap equal to brute force, φ = ΣV/L³, and the
// minimum image valid for the two largest spheres (R_i + R_j < L/2).
void check_valid(const Packing& p, const std::vector<double>& d, double tolerance = 1e-4) {
  const std::size_t n = d.size();
  REQUIRE(p.x.size() == n);
  REQUIRE(p.y.size() == n);
  REQUIRE(p.z.size() == n);
  REQUIRE(std::isfinite(p.box_length));
  REQUIRE(p.box_length > 0);
  CHECK(finite(p.x));
  CHECK(finite(p.y));
  CHECK(finite(p.z));
  CHECK(std::isfinite(p.packing_density));
  CHECK(std::isfinite(p.upper_bound));
  CHECK(std::isfinite(p.max_relative_overlap));
  long outside = 0;
  for (std::size_t i = 0; i < n; ++i)
    for (double c : {p.x[i], p.y[i], p.z[i]}) outside += !(c >= 0.0 && c < p.box_length);
  CHECK(outside == 0);
  const double worst = brute_max_overlap(p, d);
  CHECK(worst <= tolerance * (1 + 1e-9));
  CHECK(p.max_relative_overlap >= 0.0);
  CHECK(p.max_relative_overlap == doctest::Approx(std::max(0.0, worst)).epsilon(1e-9).scale(1e-15));
  CHECK(p.packing_density == doctest::Approx(recomputed_density(p, d)).epsilon(1e-12));
  std::vector<double> sorted = d;
  std::sort(sorted.begin(), sorted.end());
  CHECK(0.5 * (sorted[n - 1] + sorted[n - 2]) < 0.5 * p.box_length);
  CHECK(p.steps > 0);
  CHECK(p.seconds >= 0.0);
}

PackingOptions fast_options(std::uint64_t seed, int threads = 1) {
  PackingOptions opt;
  opt.seed = seed;
  opt.threads = threads;
  apply_accuracy(opt, Accuracy::fast);
  return opt;
}

std::string message_of(const std::vector<double>& d, const PackingOptions& opt) {
  try {
    (void)pack(d, opt);
  } catch (const SampleError& e) {
    return e.what();
  }
  return "(no SampleError)";
}

// Resident memory of this process in bytes (/proc/self/statm: pages in all, resident, …).
double resident_bytes() {
  std::ifstream statm("/proc/self/statm");
  double pages = 0, resident = 0;
  statm >> pages >> resident;
  return resident * static_cast<double>(sysconf(_SC_PAGESIZE));
}

}  // namespace

TEST_CASE("packing: monodisperse jamming, no overlaps, φ = ΣV/L³, near 0.64") {
  const std::vector<double> d(1000, 1.0);
  const Packing p = pack(d, fast_options(11));
  check_valid(p, d);
  // Random close packing of equal spheres: 0.634–0.64 for fast compression (data/validation/README.md); a
  // finite periodic sample of 1000 scatters by about ±0.005.
  CHECK(p.packing_density > 0.625);
  CHECK(p.packing_density < 0.655);
  CHECK(p.grid_levels == 1);
  CHECK(p.threads == 1);
  CHECK(p.device == "cpu");
  CHECK(p.warnings.empty());  // d/L ≈ 0.1
  CHECK_FALSE(p.reached_target);
  // Spheres across the box faces: the periodic images are part of the test.
  long across = 0;
  for (std::size_t i = 0; i < d.size(); ++i)
    for (double c : {p.x[i], p.y[i], p.z[i]}) across += c < 0.5 || c > p.box_length - 0.5;
  CHECK(across > 50);
  // Jammed, not merely overlap-free: a 1 % denser box holds overlaps somewhere.
  Packing denser = p;
  const double f = 1.0 / 1.01;  // shrink the box by 1 % in length, positions with it
  denser.box_length *= f;
  for (auto* v : {&denser.x, &denser.y, &denser.z})
    for (double& c : *v) c *= f;
  CHECK(brute_max_overlap(denser, d) > 1e-3);
}

TEST_CASE("packing: polydisperse sample in the caller's order") {
  // 800 spheres, a quarter of them 1.4× larger, in shuffled order.
  std::vector<double> d;
  for (int i = 0; i < 800; ++i) d.push_back(i % 4 == 0 ? 1.4 : 1.0);
  std::mt19937_64 rng(7);
  std::shuffle(d.begin(), d.end(), rng);
  const Packing p = pack(d, fast_options(12));
  check_valid(p, d);
  CHECK(p.packing_density > 0.63);
  CHECK(p.packing_density < 0.67);
  // The centres belong to the diameters in input order: any other assignment overlaps.
  std::vector<double> wrong = d;
  std::rotate(wrong.begin(), wrong.begin() + 1, wrong.end());
  REQUIRE(wrong != d);
  CHECK(brute_max_overlap(p, wrong) > 1e-2);
}

TEST_CASE("packing: refinement brackets the jamming density within the tolerance") {
  const std::vector<double> d(300, 1.0);
  PackingOptions standard;
  standard.seed = 13;
  standard.threads = 1;
  apply_accuracy(standard, Accuracy::standard);
  const Packing s = pack(d, standard);
  check_valid(s, d);
  // Bisection between the densest valid and the loosest jammed trial, gap ≤ density_tolerance.
  REQUIRE(s.upper_bound > 0);
  CHECK(s.upper_bound > s.packing_density);
  CHECK((s.upper_bound - s.packing_density) / s.packing_density <= standard.density_tolerance * (1 + 1e-9));
  // The refinement starts from the growth stage's state: never below the fast result.
  const Packing f = pack(d, fast_options(13));
  check_valid(f, d);
  CHECK(f.upper_bound == 0);
  CHECK(s.packing_density >= f.packing_density);
  CHECK(s.steps > f.steps);
  // A tighter tolerance gives a tighter bracket.
  PackingOptions tight = standard;
  tight.density_tolerance = 1e-4;
  const Packing t = pack(d, tight);
  check_valid(t, d);
  REQUIRE(t.upper_bound > 0);
  CHECK((t.upper_bound - t.packing_density) / t.packing_density <= 1e-4 * (1 + 1e-9));
}

TEST_CASE("packing: a warm-started bisection brackets the same way and is reproducible") {
  std::vector<double> d;
  std::mt19937_64 rng(5);
  std::lognormal_distribution<double> g(0.0, 0.3);
  for (int i = 0; i < 400; ++i) d.push_back(g(rng));
  PackingOptions opt;
  opt.seed = 7;
  opt.threads = 1;
  apply_accuracy(opt, Accuracy::standard);
  opt.density_tolerance = 1e-4;  // several trials below a jammed one
  opt.refine_warm_start = true;
  const Packing warm = pack(d, opt);
  check_valid(warm, d);
  REQUIRE(warm.upper_bound > warm.packing_density);
  CHECK((warm.upper_bound - warm.packing_density) / warm.packing_density <= opt.density_tolerance * (1 + 1e-9));
  const Packing again = pack(d, opt);
  CHECK(again.x == warm.x);  // bit for bit
  CHECK(again.packing_density == warm.packing_density);
  CHECK(again.steps == warm.steps);
  // Cold start (each trial from the densest valid state): another trajectory, the same kind of bracket.
  opt.refine_warm_start = false;
  const Packing cold = pack(d, opt);
  check_valid(cold, d);
  REQUIRE(cold.upper_bound > cold.packing_density);
  CHECK((cold.upper_bound - cold.packing_density) / cold.packing_density <= opt.density_tolerance * (1 + 1e-9));
  CHECK(cold.x != warm.x);
  // Both start from the growth stage's state: never below the fast result.
  const Packing f = pack(d, fast_options(7));
  CHECK(warm.packing_density >= f.packing_density);
  CHECK(cold.packing_density >= f.packing_density);
}

TEST_CASE("packing: accuracy presets") {
  PackingOptions opt;
  apply_accuracy(opt, Accuracy::fast);
  CHECK(opt.refine_step == 0);
  apply_accuracy(opt, Accuracy::standard);
  const PackingOptions defaults;
  CHECK(opt.refine_step == defaults.refine_step);
  CHECK(opt.density_tolerance == defaults.density_tolerance);
  CHECK(opt.refine_budget == defaults.refine_budget);
  apply_accuracy(opt, Accuracy::fine);
  CHECK(opt.refine_step > 0);
  CHECK(opt.refine_step < defaults.refine_step);
  CHECK(opt.density_tolerance < defaults.density_tolerance);
}

TEST_CASE("packing: same seed and thread count give the identical result to the last digit") {
  std::vector<double> d;
  std::mt19937_64 rng(8);
  std::lognormal_distribution<double> g(0.0, 0.25);
  for (int i = 0; i < 250; ++i) d.push_back(g(rng));
  PackingOptions opt;
  opt.seed = 14;
  apply_accuracy(opt, Accuracy::standard);
  std::vector<Packing> runs;
  for (int threads : {1, 2}) {
    CAPTURE(threads);
    opt.threads = threads;
    // The refinement at 1 thread; growth and settle only at 2 (2 threads on a loaded CI
    // machine are slow, and the growth stage is where the threaded kernels do all the work).
    apply_accuracy(opt, threads == 1 ? Accuracy::standard : Accuracy::fast);
    const Packing a = pack(d, opt);
    const Packing b = pack(d, opt);
    check_valid(a, d);
    CHECK(a.threads == threads);
    CHECK(a.x == b.x);  // bit for bit
    CHECK(a.y == b.y);
    CHECK(a.z == b.z);
    CHECK(a.box_length == b.box_length);
    CHECK(a.packing_density == b.packing_density);
    CHECK(a.upper_bound == b.upper_bound);
    CHECK(a.max_relative_overlap == b.max_relative_overlap);
    CHECK(a.steps == b.steps);
    CHECK(a.neighbour_rebuilds == b.neighbour_rebuilds);
    runs.push_back(a);
  }
  // Other thread counts may differ in the last digits, not in the physics.
  CHECK(runs[1].packing_density == doctest::Approx(runs[0].packing_density).epsilon(0.01));
  // Another seed is another packing.
  opt.threads = 1;
  apply_accuracy(opt, Accuracy::standard);
  opt.seed = 15;
  const Packing other = pack(d, opt);
  check_valid(other, d);
  CHECK(other.x != runs[0].x);
  CHECK(other.packing_density == doctest::Approx(runs[0].packing_density).epsilon(0.01));
}

TEST_CASE("packing: partial list updates give a valid, reproducible packing of a broad sample") {
  // 3000 spheres, diameters log-uniform over a factor 20 (rattlers among large spheres): the
  // trips come from a few fast spheres, and update_movers answers most of them.
  std::vector<double> d;
  std::mt19937_64 rng(9);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int i = 0; i < 3000; ++i) d.push_back(std::pow(20.0, u(rng)));
  PackingOptions opt = fast_options(16);
  opt.threads = 2;
  opt.list_mover_share = 0.25;
  const Packing a = pack(d, opt);
  const Packing b = pack(d, opt);
  check_valid(a, d);
  CHECK(a.neighbour_updates > 0);
  CHECK(a.x == b.x);  // bit for bit
  CHECK(a.packing_density == b.packing_density);
  CHECK(a.steps == b.steps);
  CHECK(a.neighbour_updates == b.neighbour_updates);
  // Against full rebuilds only: fewer builds, the same physics.
  opt.list_mover_share = 0.0;
  const Packing full = pack(d, opt);
  check_valid(full, d);
  CHECK(full.neighbour_updates == 0);
  CHECK(a.neighbour_rebuilds < full.neighbour_rebuilds);
  CHECK(a.packing_density == doctest::Approx(full.packing_density).epsilon(0.01));
}

// An estimate packs its fractions one after the other: the engine's arrays must go back to the
// system when a packing ends, or the next fraction's peak stacks on this one's (bench/README.md,
// "Peak memory of an estimate"). Kept afterwards: the output's three coordinates, 24 B a sphere.
TEST_CASE("packing: a finished packing hands the engine's memory back to the system" * doctest::skip(resos_test::sanitize_build)) {
  const PackingOptions opt = fast_options(5);
  (void)pack(std::vector<double>(2000, 1.0), opt);  // the runtime's one-off allocations
  const std::vector<double> d(40000, 1.0);
  const double before = resident_bytes();
  const Packing p = pack(d, opt);
  const double kept = resident_bytes() - before;
  REQUIRE(p.x.size() == d.size());
  const double output = 24.0 * static_cast<double>(d.size());
  MESSAGE("resident after the packing: +" << kept / 1e6 << " MB, the output " << output / 1e6 << " MB");
  CHECK(kept < output + 2e6);  // the engine alone holds ~10 MB (≈ 250 B a sphere)
}

TEST_CASE("packing: early stop at a target density") {
  const std::vector<double> d(300, 1.0);
  for (Accuracy accuracy : {Accuracy::fast, Accuracy::standard}) {
    CAPTURE(static_cast<int>(accuracy));
    PackingOptions opt;
    opt.seed = 16;
    opt.threads = 1;
    apply_accuracy(opt, accuracy);
    SUBCASE("a target well below jamming") {
      opt.target_density = 0.55;
      const Packing p = pack(d, opt);
      check_valid(p, d);
      CHECK(p.reached_target);
      CHECK(p.packing_density >= 0.55);
      CHECK(p.packing_density < 0.55 * 1.005);  // the first valid state at the target, not jamming
      CHECK(p.upper_bound == 0);                // stopped before any jammed trial
    }
    SUBCASE("a target just below jamming") {
      opt.target_density = 0.625;
      const Packing p = pack(d, opt);
      check_valid(p, d);
      CHECK(p.reached_target);
      CHECK(p.packing_density >= 0.625);
      CHECK(p.packing_density < 0.625 * 1.005);
    }
    SUBCASE("a target above jamming is not reached and says so") {
      opt.target_density = 0.70;
      const Packing p = pack(d, opt);
      check_valid(p, d);
      CHECK_FALSE(p.reached_target);
      CHECK(p.packing_density < 0.70);
      CHECK(p.packing_density > 0.62);  // still a jammed packing
    }
  }
}

TEST_CASE("packing: bad samples are SampleErrors that say why") {
  const PackingOptions opt = fast_options(17);
  const double nan = std::numeric_limits<double>::quiet_NaN(), inf = std::numeric_limits<double>::infinity();
  SUBCASE("N < 2") {
    CHECK_THROWS_AS(pack(std::vector<double>{}, opt), SampleError);
    CHECK_THROWS_AS(pack(std::vector<double>{1.0}, opt), SampleError);
    CHECK(message_of({1.0}, opt).find("at least 2") != std::string::npos);
  }
  SUBCASE("zero, negative and non-finite diameters name the sphere") {
    for (double bad : {0.0, -1.0, nan, inf, -inf}) {
      CAPTURE(bad);
      std::vector<double> d(50, 1.0);
      d[7] = bad;
      CHECK_THROWS_AS(pack(d, opt), SampleError);
      const std::string m = message_of(d, opt);
      CHECK(m.find("sphere 7") != std::string::npos);
    }
  }
  SUBCASE("spheres too large for the box name themselves and what would fit") {
    // Two spheres d = 1 among 100 of d = 0.01: the box can never shrink below L = 2, at
    // φ ≈ 0.13, so the two cannot jam with R_i + R_j < L/2.
    std::vector<double> d(100, 0.01);
    d.push_back(1.0);
    d.push_back(1.0);
    std::mt19937_64 rng(9);
    std::shuffle(d.begin(), d.end(), rng);
    CHECK_THROWS_AS(pack(d, opt), SampleError);
    const std::string m = message_of(d, opt);
    CHECK(m.find("too large") != std::string::npos);
    CHECK(m.find("d = 1") != std::string::npos);         // names the spheres
    CHECK(m.find("What would fit") != std::string::npos);  // and what would fit
    CHECK(m.find("nan") == std::string::npos);
    CHECK(m.find("inf") == std::string::npos);
  }
  SUBCASE("N = 2: two spheres cannot jam inside the minimum-image limit; a clean error, no NaN") {
    for (const auto& d : {std::vector<double>{1.0, 1.0}, std::vector<double>{1.0, 0.3}, std::vector<double>{1e-6, 2e-6}}) {
      CHECK_THROWS_AS(pack(d, opt), SampleError);
      const std::string m = message_of(d, opt);
      CHECK(m.find("too large") != std::string::npos);
      CHECK(m.find("nan") == std::string::npos);
      CHECK(m.find("inf") == std::string::npos);
    }
  }
  SUBCASE("bad options and an exhausted step budget are other errors") {
    const std::vector<double> d(100, 1.0);
    PackingOptions o = opt;
    o.max_relative_overlap = 0;
    CHECK_THROWS_AS(pack(d, o), std::invalid_argument);
    o = opt;
    o.density_tolerance = -1;
    CHECK_THROWS_AS(pack(d, o), std::invalid_argument);
    o = opt;
    o.max_steps = 200;
    CHECK_THROWS_AS(pack(d, o), std::runtime_error);
  }
}

TEST_CASE("packing: pairs just below L/2 work (d_max/L ≈ 0.43 and 0.47)") {
  // 8 spheres d = 1 among 560 of d = 0.25: jammed near φ ≈ 0.7 at L ≈ 2.3.
  std::vector<double> d(560, 0.25);
  d.insert(d.begin() + 100, 8, 1.0);
  const Packing p = pack(d, fast_options(18));
  check_valid(p, d);
  const double ratio = 1.0 / p.box_length;
  CHECK(ratio > 0.38);
  CHECK(ratio < 0.5);
  // Finite-size warning above d_max/L = 0.25.
  REQUIRE(p.warnings.size() == 1);
  CHECK(p.warnings[0].find("d_max/L") != std::string::npos);
  // Fewer small spheres: the 8 large ones jam at d_max/L ≈ 0.47, still R_i + R_j < L/2.
  std::vector<double> e(300, 0.25);
  e.insert(e.begin() + 100, 8, 1.0);
  const Packing q = pack(e, fast_options(18));
  check_valid(q, e);
  CHECK(1.0 / q.box_length > 0.45);
}

TEST_CASE("packing: stress, size ratio 1000") {
  // 400 spheres d = 1 jam; 100 of d = 0.001 rattle in the gaps (size ratio 1000, two levels).
  std::vector<double> d;
  for (int i = 0; i < 500; ++i) d.push_back(i % 5 == 0 ? 0.001 : 1.0);
  const Packing p = pack(d, fast_options(19));
  check_valid(p, d);
  CHECK(p.grid_levels == 2);
  CHECK(p.packing_density > 0.6);
  CHECK(p.packing_density < 0.66);
}

TEST_CASE("packing: stress, nearly monodisperse") {
  // Diameters equal to 1e-9: one level, no degenerate band arithmetic.
  std::vector<double> d;
  std::mt19937_64 rng(10);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int i = 0; i < 500; ++i) d.push_back(1.0 + 1e-9 * u(rng));
  const Packing p = pack(d, fast_options(20));
  check_valid(p, d);
  CHECK(p.grid_levels == 1);
  CHECK(p.packing_density > 0.62);
  CHECK(p.packing_density < 0.655);
  // Tiny absolute sizes: the same numbers scaled by 1e-6 (the engine works in relative units).
  std::vector<double> tiny = d;
  for (double& v : tiny) v *= 1e-6;
  const Packing q = pack(tiny, fast_options(20));
  check_valid(q, tiny);
  CHECK(q.packing_density == doctest::Approx(p.packing_density).epsilon(0.01));
}

TEST_CASE("packing: stress, one large sphere among many small") {
  // One sphere d = 1 among 1500 of d = 0.15: d_max/L ≈ 0.6 is fine for a single large sphere
  // (its largest pair with a small one has R_i + R_j ≈ 0.34 L).
  std::vector<double> d(1500, 0.15);
  d.insert(d.begin() + 700, 1.0);
  const Packing p = pack(d, fast_options(21));
  check_valid(p, d);
  CHECK(p.grid_levels == 2);
  CHECK(p.packing_density > 0.62);
  CHECK(p.packing_density < 0.7);
  CHECK_FALSE(p.warnings.empty());  // d_max/L > 0.25
  // The large sphere is surrounded: many small spheres within 1 % of contact.
  long shell = 0;
  const double L = p.box_length;
  for (std::size_t j = 0; j < d.size(); ++j) {
    if (j == 700) continue;
    double dx = p.x[j] - p.x[700], dy = p.y[j] - p.y[700], dz = p.z[j] - p.z[700];
    dx -= L * std::nearbyint(dx / L);
    dy -= L * std::nearbyint(dy / L);
    dz -= L * std::nearbyint(dz / L);
    shell += std::sqrt(dx * dx + dy * dy + dz * dz) < 1.01 * 0.5 * (1.0 + 0.15);
  }
  CHECK(shell >= 20);
}

TEST_CASE("packing: progress reports known stages and finite numbers") {
  const std::vector<double> d(300, 1.0);
  PackingOptions opt;
  opt.seed = 22;
  opt.threads = 1;
  apply_accuracy(opt, Accuracy::standard);
  std::vector<PackingProgress> seen;
  std::vector<std::string> stages;
  opt.progress = [&](const PackingProgress& p) {
    seen.push_back(p);
    stages.emplace_back(p.stage);
  };
  const Packing p = pack(d, opt);
  check_valid(p, d);
  REQUIRE(!seen.empty());
  const std::set<std::string> known = {"relax", "compress", "settle", "hold", "refine", "bisect", "verify"};
  for (std::size_t k = 0; k < seen.size(); ++k) {
    CAPTURE(stages[k]);
    CHECK(known.count(stages[k]) == 1);
    CHECK(std::isfinite(seen[k].packing_density));
    CHECK(seen[k].packing_density > 0);
    CHECK(seen[k].packing_density < 1);
    CHECK(std::isfinite(seen[k].max_relative_overlap));
    CHECK(std::isfinite(seen[k].seconds));
    if (k > 0) CHECK(seen[k].steps >= seen[k - 1].steps);
  }
  CHECK(seen.back().steps <= p.steps);
}

// A few large spheres among many small ones: 12 spheres d = 6.4 among 2000 of d = 1 (60 % of the
// volume large). A binary mixture at size ratio 6.4 must pack denser than equal spheres (0.64);
// how much denser is set by the contact law. With the plain law (U = Σ δ²) a large pair is the
// softest contact, the small spheres around squeeze it to the overlap bound and growth stops
// early; the weighted law (pair stiffness ∝ effective radius) deforms all pairs alike.
// Binary mixtures of size ratio ~6.5 and 60–70 % coarse jam at 0.75–0.80 (Furnas; Yerazunis
// et al. 1965 measured 0.80 at ratio 7 with 70 % coarse, vibrated).
TEST_CASE("packing: a bidisperse mixture (size ratio 6.4, 60 % large) packs denser than equal spheres, densest with the weighted law") {
  std::vector<double> d(2000, 1.0);
  d.insert(d.begin() + 1000, 12, 6.4);
  PackingOptions opt;
  opt.seed = 3;
  opt.threads = 1;
  apply_accuracy(opt, Accuracy::standard);
  const Packing weighted = pack(d, opt);
  opt.contact_law = ContactLaw::plain;
  const Packing plain = pack(d, opt);
  check_valid(weighted, d);
  check_valid(plain, d);
  // Native build: 0.767 weighted, 0.723 plain (a similar sample, bench_engine seed 3).
  CHECK(plain.packing_density > 0.66);
  CHECK(weighted.packing_density > plain.packing_density + 0.02);
  CHECK(weighted.packing_density > 0.74);
  CHECK(weighted.packing_density < 0.80);
  CHECK(weighted.upper_bound > weighted.packing_density);
}

TEST_CASE("packing: the annealed settle packs a three-size mixture denser, and is chosen by polydispersity") {
  // Diameters 1, 2, 4 with volume shares 30/30/40 %, 3000 spheres in all (numbers ∝ share/d³).
  const double share[3] = {30, 30, 40}, size[3] = {1, 2, 4};
  double w[3], wt = 0;
  for (int c = 0; c < 3; ++c) wt += w[c] = share[c] / (size[c] * size[c] * size[c]);
  std::vector<double> d;
  for (int c = 0; c < 3; ++c) d.insert(d.end(), static_cast<std::size_t>(std::lround(3000 * w[c] / wt)), size[c]);
  PackingOptions opt = fast_options(2);
  opt.anneal = Anneal::automatic;
  const Packing annealed = pack(d, opt);  // automatic: std(d)/mean(d) ≈ 0.3
  opt.anneal = Anneal::off;
  const Packing plain = pack(d, opt);
  check_valid(annealed, d);
  check_valid(plain, d);
  CHECK(annealed.annealed);
  CHECK_FALSE(plain.annealed);
  CHECK(annealed.polydispersity == doctest::Approx(0.3).epsilon(0.2));
  // Seeds 2–4 (native build): 0.7089 / 0.7076 / 0.7069 annealed against 0.6954 / 0.6954 / 0.6965.
  CHECK(annealed.packing_density > plain.packing_density + 0.006);
  CHECK(annealed.packing_density < 0.74);
  // Equal spheres: nothing to anneal, the plain protocol.
  const std::vector<double> mono(500, 1.0);
  PackingOptions mono_opt = fast_options(2);
  mono_opt.anneal = Anneal::automatic;
  CHECK_FALSE(pack(mono, mono_opt).annealed);
}
