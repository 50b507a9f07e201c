// Spheres per sample under a box target (docs/method.md §2, "Spheres per sample";
// resos/setup.hpp, sphere_counts): a sample whose expected d_max/L x exceeds the target t holds
// N·(x/t)³ spheres, all samples of a repetition together at most the sphere budget.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>
#include <string>
#include <vector>

#include "io/mixture_file.hpp"
#include "resos/mixture.hpp"
#include "resos/setup.hpp"

using namespace resos;

namespace {

NumberDistribution example_psd(const std::string& name) {
  return number_distribution(io::read_mixture_file(std::string(RESOS_SOURCE_DIR) + "/examples/" + name));
}

std::size_t sum(const std::vector<std::size_t>& v) { return std::accumulate(v.begin(), v.end(), std::size_t{0}); }

}  // namespace

TEST_CASE("sphere_counts: needs that fit are rounded up; over the budget they share a common cap") {
  // Σ need = 1600 ≤ 2000: each need, rounded up
  CHECK(sphere_counts({100.0, 499.2, 1000.5}, 100, 2000) == std::vector<std::size_t>{100, 500, 1001});
  // Σ need = 1600 > 1200: λ with 100 + 500 + λ = 1200, λ = 600 (the two small needs are met)
  CHECK(sphere_counts({100.0, 500.0, 1000.0}, 100, 1200) == std::vector<std::size_t>{100, 500, 600});
  // λ below the second need: 100 + 2λ = 700, λ = 300; order of the needs does not matter
  CHECK(sphere_counts({1000.0, 100.0, 500.0}, 100, 700) == std::vector<std::size_t>{300, 100, 300});
  // the budget holds exactly N each: N each
  CHECK(sphere_counts({400.0, 900.0}, 100, 200) == std::vector<std::size_t>{100, 100});
  // even N each is over the budget: N each, the budget is not enforced below N
  CHECK(sphere_counts({400.0, 900.0, 100.0}, 100, 250) == std::vector<std::size_t>{100, 100, 100});
  CHECK(sphere_counts({}, 100, 1000).empty());
  // Σ need = 201 fits, but Σ ⌈need⌉ = 202 does not: the common cap 100.5, rounded down
  CHECK(sphere_counts({100.5, 100.5}, 100, 201) == std::vector<std::size_t>{100, 100});
  // a capped result uses the budget to within one sphere per sample
  const std::vector<std::size_t> c = sphere_counts({1234.5, 5678.9, 150.0, 99999.0}, 100, 20000);
  CHECK(sum(c) <= 20000);
  CHECK(sum(c) >= 20000 - 4);
  CHECK(c[2] == 150);
}

TEST_CASE("sphere_counts: Fuller3's two samples reach the target; the fractions and windows stay those of N") {
  const NumberDistribution psd = example_psd("fuller3.toml");
  SetupOptions o;  // N = 50 000, m = 2: fraction 1's window up to the 6 mm beads
  o.fractions = 2;
  o.active_share = 0.5;
  const Setup plain = make_setup(psd, o);
  o.box_target = 0.15;
  const Setup s = make_setup(psd, o);
  REQUIRE(plain.fractions == 2);
  REQUIRE(s.fractions == plain.fractions);
  CHECK(s.box_target == 0.15);
  CHECK(s.sphere_budget == default_sphere_budget);
  CHECK(plain.box_target == 0.0);
  std::size_t total = 0;
  for (std::size_t k = 0; k < s.fraction.size(); ++k) {
    const FractionSetup& a = plain.fraction[k];
    const FractionSetup& b = s.fraction[k];
    CAPTURE(k);
    CHECK(a.n == o.n);
    CHECK(b.lower == a.lower);
    CHECK(b.upper == a.upper);
    CHECK(b.window_upper == a.window_upper);
    CHECK(b.p == a.p);
    CHECK(b.active_share == a.active_share);
    // n = ⌈N·(x/t)³⌉ from the d_max/L at N, and the box edge grows as n^{1/3}
    const double x = a.expected_dmax_over_l / 0.15;
    CHECK(b.n == static_cast<std::size_t>(std::ceil(50000.0 * x * x * x)));
    CHECK(b.expected_dmax_over_l <= 0.15 * (1 + 1e-12));
    CHECK(b.expected_dmax_over_l == doctest::Approx(0.15).epsilon(1e-5));
    CHECK(b.expected_box_length == doctest::Approx(a.expected_box_length * std::cbrt(static_cast<double>(b.n) / 50000.0)));
    CHECK(b.expected_active + b.expected_boundary == doctest::Approx(static_cast<double>(b.n)));
    CHECK(b.expected_active == doctest::Approx(a.expected_active * static_cast<double>(b.n) / 50000.0));
    total += b.n;
  }
  CHECK(s.spheres() == total);
  CHECK(plain.spheres() == 2 * o.n);
  CHECK(total <= default_sphere_budget);
  // the last sample holds n·p(τ)/range of the largest class
  const FractionSetup& last = s.fraction.back();
  CHECK(s.beta_effective == doctest::Approx(static_cast<double>(last.n) * s.largest_probability / last.range_share));
}

TEST_CASE("sphere_counts: a sample already within the target keeps N; the wide example's 29 samples keep N") {
  SetupOptions o;
  o.box_target = 0.3;  // Fuller1's single packing: d_max/L 0.15 at N = 50 000
  const Setup fuller1 = make_setup_within_limit(example_psd("fuller1.toml"), o);
  REQUIRE(fuller1.nonempty().size() == 1);
  CHECK(fuller1.nonempty().front()->n == o.n);
  CHECK(fuller1.spheres() == o.n);

  o.box_target = 0.15;
  const Setup wide = make_setup_within_limit(example_psd("concrete_wide.toml"), o);
  REQUIRE(wide.nonempty().size() == 29);
  for (const FractionSetup* f : wide.nonempty()) CHECK(f->n == o.n);
  CHECK(std::any_of(wide.notes.begin(), wide.notes.end(),
                    [](const std::string& n) { return n.find("exceed the sphere budget 500000: every sample holds N spheres") != std::string::npos; }));
}

TEST_CASE("sphere_counts: the default setup keeps one packing of Fuller3 when more spheres bring it within the limit") {
  const NumberDistribution psd = example_psd("fuller3.toml");
  SetupOptions o;  // N = 50 000: one packing has its 10 mm beads at d_max/L 0.42 > 0.4
  const Setup single = make_setup(psd, o);
  REQUIRE(single.fractions == 1);
  const double x = single.fraction[0].expected_dmax_over_l / 0.2;
  REQUIRE(x > 0.4 / 0.2);
  REQUIRE(make_setup_within_limit(psd, o).fractions == 2);  // at N: more fractions

  o.box_target = 0.2;  // need N·(0.42/0.2)³ ≈ 4.4·10^5 spheres, within the budget
  const Setup s = make_setup_within_limit(psd, o);
  REQUIRE(s.fractions == 1);
  CHECK(s.fraction[0].n == static_cast<std::size_t>(std::ceil(50000.0 * x * x * x)));
  CHECK(s.fraction[0].expected_dmax_over_l <= 0.2 * (1 + 1e-12));
  CHECK_FALSE(s.fraction[0].over_limit);
  CHECK(std::none_of(s.notes.begin(), s.notes.end(), [](const std::string& n) { return n.find("took m =") != std::string::npos; }));

  o.sphere_budget = 52000;  // too few spheres to bring one packing within the limit (0.41): more fractions
  const Setup t = make_setup_within_limit(psd, o);
  CHECK(t.fractions == 2);
  CHECK(t.spheres() == 2 * 50000);  // two samples of N are over the budget: N each
  CHECK(std::any_of(t.notes.begin(), t.notes.end(), [](const std::string& n) { return n.find("took m = 2") != std::string::npos; }));
}

TEST_CASE("sphere_counts: a budget smaller than the needs caps the largest samples, and says so") {
  const NumberDistribution psd = example_psd("fuller3.toml");
  SetupOptions o;
  o.fractions = 2;
  o.active_share = 0.5;
  o.box_target = 0.1;
  o.sphere_budget = 400000;  // the needs are about 1.0·10^6 and 2.7·10^5
  const Setup s = make_setup(psd, o);
  REQUIRE(s.nonempty().size() == 2);
  CHECK(s.spheres() <= 400000);
  CHECK(s.spheres() >= 400000 - 2);
  CHECK(s.fraction[0].n == s.fraction[1].n);  // both above λ = 200 000
  CHECK(s.fraction[0].expected_dmax_over_l > 0.1);
  CHECK(std::any_of(s.notes.begin(), s.notes.end(), [](const std::string& n) { return n.find("the largest samples are capped") != std::string::npos; }));
}

TEST_CASE("sphere_counts: bad targets and budgets are errors naming the option") {
  const NumberDistribution psd = example_psd("fuller3.toml");
  auto message = [&](const SetupOptions& o) {
    try {
      (void)make_setup(psd, o);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  SetupOptions o;
  o.box_target = 0.6;
  CHECK(message(o).find("--box-target: the target d_max/L must lie in (0, 0.5]") != std::string::npos);
  o.box_target = 0.0;
  CHECK(message(o).find("--box-target: the target d_max/L must lie in (0, 0.5]") != std::string::npos);
  o.box_target = 0.2;
  o.sphere_budget = 1000;
  CHECK(message(o).find("--sphere-budget: the budget must hold at least N = 50000 spheres") != std::string::npos);
}
