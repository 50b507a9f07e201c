// Setup of the fractions (docs/method.md §1) and the boundary window (§2) on hand-computed cases.
#include <doctest/doctest.h>

#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

#include "resos/number_distribution.hpp"
#include "resos/setup.hpp"

using namespace resos;

namespace {

NumberDistribution psd_of(std::vector<double> d, std::vector<double> p) { return make_number_distribution(std::move(d), std::move(p)); }

// A distribution whose largest class has p(τ) = 1e-6 (for the three-way relation).
NumberDistribution rare_top() { return psd_of({1, 2, 4, 8}, {0.7, 0.2, 0.1 - 1e-6, 1e-6}); }

bool throws_mentioning(const NumberDistribution& psd, const SetupOptions& o, const std::string& fragment) {
  try {
    (void)make_setup(psd, o);
  } catch (const std::invalid_argument& e) {
    const std::string what = e.what();
    CAPTURE(what);
    return what.find(fragment) != std::string::npos;
  }
  return false;
}

}  // namespace

TEST_CASE("setup: one packing when N·p(τ) ≥ β") {
  SetupOptions o;
  o.n = 100;
  o.beta = 1.0;
  const Setup s = make_setup(psd_of({1, 2}, {0.5, 0.5}), o);  // N·p(τ) = 50 ≥ 1
  CHECK(s.fractions == 1);
  CHECK(s.effective == 1);
  CHECK(s.mode == "single");
  REQUIRE(s.fraction.size() == 1);
  const auto& f = s.fraction[0];
  CHECK(f.lower == 0.0);
  CHECK(f.upper == 2.0);
  CHECK(f.p == doctest::Approx(1.0));
  CHECK(f.last);
  CHECK(f.expected_active == doctest::Approx(100.0));
  CHECK(f.expected_boundary == doctest::Approx(0.0));
  CHECK(s.beta_effective == doctest::Approx(50.0));
  // asking for 5 fractions changes nothing: K/N would be ≤ 0
  o.fractions = 5;
  CHECK(make_setup(psd_of({1, 2}, {0.5, 0.5}), o).fractions == 1);
}

TEST_CASE("setup: any two of m, K/N, β fix the third") {
  const auto psd = rare_top();
  const double np = 1000 * 1e-6;  // N·p(τ)
  SetupOptions o;
  o.n = 1000;
  o.no_boundary = true;

  // K/N and β → smallest m: 1 + ⌈ln(1e-3)/ln(0.5)⌉ = 1 + ⌈9.966⌉ = 11
  o.active_share = 0.5;
  o.beta = 1.0;
  Setup s = make_setup(psd, o);
  CHECK(s.fractions == 11);
  CHECK(fractions_for(np, 1.0, 0.5) == 11);
  // m = 10 would not reach β: N·p(τ)/(1 − K/N)^{m−1} = 1e-3·2^9 = 0.512 < 1; m = 11 does: 1.024
  CHECK(np / std::pow(0.5, 9) < 1.0);
  CHECK(np / std::pow(0.5, 10) >= 1.0);

  // m and β → K/N = 1 − (N·p(τ)/β)^{1/(m−1)} = 1 − 1e-3^{0.1}
  o.active_share.reset();
  o.fractions = 11;
  s = make_setup(psd, o);
  CHECK(s.active_share == doctest::Approx(1.0 - std::pow(1e-3, 0.1)));
  CHECK(s.active_share == doctest::Approx(0.4988127).epsilon(1e-6));
  CHECK(active_share_for(np, 1.0, 11) == doctest::Approx(0.4988127).epsilon(1e-6));

  // m and K/N → β = N·p(τ)/(1 − K/N)^{m−1} = 1e-3·2^10 = 1.024
  o.beta.reset();
  o.active_share = 0.5;
  s = make_setup(psd, o);
  CHECK(s.beta == doctest::Approx(1.024));
  CHECK(s.active_share == 0.5);

  // all three, consistent: accepted; inconsistent: a clear error
  o.beta = 1.0;
  o.active_share = 1.0 - std::pow(1e-3, 0.1);
  CHECK_NOTHROW((void)make_setup(psd, o));
  o.active_share = 0.5;
  CHECK(throws_mentioning(psd, o, "inconsistent"));
}

TEST_CASE("setup: boundaries t_i = F⁻¹(1 − (1 − K/N)^i) and p_i by hand") {
  // F: 0.5 at 1, 0.75 at 2, 0.875 at 3, 1 at 4
  const auto psd = psd_of({1, 2, 3, 4}, {0.5, 0.25, 0.125, 0.125});
  SetupOptions o;
  o.n = 1'000'000;  // large: every window fits below d_max/L = 0.4
  o.fractions = 3;
  o.active_share = 0.5;
  const Setup s = make_setup(psd, o);
  REQUIRE(s.fraction.size() == 3);
  CHECK(s.fraction[0].lower == 0.0);
  CHECK(s.fraction[0].upper == 1.0);  // F⁻¹(0.5)
  CHECK(s.fraction[1].upper == 2.0);  // F⁻¹(0.75)
  CHECK(s.fraction[2].upper == 4.0);  // T
  CHECK(s.fraction[0].p == doctest::Approx(0.5));
  CHECK(s.fraction[1].p == doctest::Approx(0.25));
  CHECK(s.fraction[2].p == doctest::Approx(0.25));
  // full windows: R_1 = 0.5/1, R_2 = 0.25/0.5, last fraction all active
  CHECK(s.fraction[0].window_upper == 4.0);
  CHECK(s.fraction[0].boundary_ratio == doctest::Approx(4.0));
  CHECK(s.fraction[0].active_share == doctest::Approx(0.5));
  CHECK(s.fraction[1].active_share == doctest::Approx(0.5));
  CHECK(s.fraction[1].boundary_ratio == doctest::Approx(2.0));
  CHECK(s.fraction[2].active_share == doctest::Approx(1.0));
  CHECK(s.fraction[2].last);
  CHECK(s.fraction[0].expected_active == doctest::Approx(500000));
  CHECK(s.fraction[0].expected_boundary == doctest::Approx(500000));
  CHECK(s.fraction[1].cdf_lower == doctest::Approx(0.5));
  CHECK(s.fraction[1].cdf_upper == doctest::Approx(1.0));
  CHECK(s.fraction[0].size_ratio == doctest::Approx(4.0));
  CHECK(s.effective == 3);

  // no boundary spheres: every sample is its fraction alone
  o.no_boundary = true;
  const Setup nb = make_setup(psd, o);
  CHECK(nb.fraction[0].active_share == doctest::Approx(1.0));
  CHECK(nb.fraction[0].expected_boundary == doctest::Approx(0.0));
  CHECK(nb.fraction[0].window_upper == 1.0);
}

TEST_CASE("setup: coinciding boundaries give empty fractions and the effective m") {
  // F(1) = 0.9: t_1 = F⁻¹(0.5), t_2 = F⁻¹(0.75), t_3 = F⁻¹(0.875) all equal 1
  const auto psd = psd_of({1, 2}, {0.9, 0.1});
  SetupOptions o;
  o.n = 1000;
  o.fractions = 4;
  o.active_share = 0.5;
  const Setup s = make_setup(psd, o);
  REQUIRE(s.fraction.size() == 4);
  CHECK(s.fraction[0].upper == 1.0);
  CHECK(s.fraction[1].upper == 1.0);
  CHECK(s.fraction[2].upper == 1.0);
  CHECK_FALSE(s.fraction[0].empty);
  CHECK(s.fraction[1].empty);
  CHECK(s.fraction[2].empty);
  CHECK_FALSE(s.fraction[3].empty);
  CHECK(s.fraction[1].p == 0.0);
  CHECK(s.fraction[3].p == doctest::Approx(0.1));
  CHECK(s.fraction[3].lower == 1.0);
  CHECK(s.fraction[3].last);
  CHECK(s.effective == 2);
  CHECK(s.nonempty().size() == 2);
}

TEST_CASE("setup: equal-weight, per-class and user boundaries") {
  const auto psd = psd_of({1, 2, 3, 4}, {0.25, 0.25, 0.25, 0.25});
  SetupOptions o;
  o.n = 100000;
  o.no_boundary = true;
  o.equal_weight = true;
  o.fractions = 4;
  Setup s = make_setup(psd, o);  // t_i = F⁻¹(i/4) = i
  REQUIRE(s.fraction.size() == 4);
  for (int i = 0; i < 4; ++i) {
    CHECK(s.fraction[static_cast<std::size_t>(i)].upper == doctest::Approx(i + 1.0));
    CHECK(s.fraction[static_cast<std::size_t>(i)].p == doctest::Approx(0.25));
  }

  SetupOptions c;
  c.n = 100000;
  c.fraction_per_class = true;
  s = make_setup(psd_of({1, 2, 5}, {0.6, 0.3, 0.1}), c);
  CHECK(s.mode == "per_class");
  REQUIRE(s.fraction.size() == 3);
  CHECK(s.fraction[0].upper == 1.0);
  CHECK(s.fraction[1].upper == 2.0);
  CHECK(s.fraction[2].upper == 5.0);

  SetupOptions u;
  u.n = 100000;
  u.boundaries = {1.5, 2.5};
  s = make_setup(psd_of({1, 2, 3}, {0.5, 0.3, 0.2}), u);
  REQUIRE(s.fraction.size() == 3);
  CHECK(s.fraction[0].p == doctest::Approx(0.5));
  CHECK(s.fraction[1].p == doctest::Approx(0.3));
  CHECK(s.fraction[2].p == doctest::Approx(0.2));
  CHECK(s.fraction[1].d_min_active == 2.0);
  CHECK(s.fraction[1].d_max_active == 2.0);
}

TEST_CASE("setup: the window is the largest one whose expected d_max/L stays below the limit") {
  // classes 1 (p = 0.999) and 10 (p = 0.001), boundary at 1: fraction 1 = (0, 1]
  const auto psd = psd_of({1, 10}, {0.999, 0.001});
  SetupOptions o;
  o.boundaries = {1.0};
  o.n = 1000;
  const double phi = o.density_guess;
  // with the window up to 10: L³ = N·π/6·(0.999 + 0.001·1000)/φ
  auto box = [&](double n, double mean_d3) { return std::cbrt(n * std::numbers::pi / 6.0 * mean_d3 / phi); };
  CHECK(10.0 / box(1000, 1.999) > 0.4);  // too large at N = 1000: no boundary spheres
  Setup s = make_setup(psd, o);
  CHECK(s.fraction[0].boundary_ratio == doctest::Approx(1.0));
  CHECK(s.fraction[0].expected_boundary == doctest::Approx(0.0));
  CHECK(s.fraction[0].expected_dmax_over_l == doctest::Approx(1.0 / box(1000, 1.0)));
  CHECK_FALSE(s.fraction[0].over_limit);

  o.n = 1'000'000;  // fits at N = 1e6
  CHECK(10.0 / box(1e6, 1.999) < 0.4);
  s = make_setup(psd, o);
  CHECK(s.fraction[0].boundary_ratio == doctest::Approx(10.0));
  CHECK(s.fraction[0].active_share == doctest::Approx(0.999));
  CHECK(s.fraction[0].expected_boundary == doctest::Approx(1000.0));
  CHECK(s.fraction[0].expected_dmax_over_l == doctest::Approx(10.0 / box(1e6, 1.999)));

  // the user's ρ overrides the choice; a tighter limit closes the window again
  o.boundary_ratio = 1.0;
  CHECK(make_setup(psd, o).fraction[0].expected_boundary == doctest::Approx(0.0));
  o.boundary_ratio.reset();
  o.dmax_over_l_limit = 0.01;
  s = make_setup(psd, o);
  CHECK(s.fraction[0].expected_boundary == doctest::Approx(0.0));
}

TEST_CASE("setup: a fraction whose sample would hold under one active sphere is merged") {
  // fraction (1, 2] has p = 1e-7 against a window with 0.1 of mass: N·R_2 = 1000·1e-6 < 1
  const auto psd = psd_of({1, 2, 3}, {0.9 - 1e-7, 1e-7, 0.1});
  SetupOptions o;
  o.n = 1000;
  o.boundaries = {1.0, 2.0};
  o.boundary_ratio = 1.5;  // window of fraction 2 reaches class 3
  const Setup s = make_setup(psd, o);
  REQUIRE(s.fraction.size() == 3);
  CHECK(s.fraction[1].merged);
  CHECK(s.fraction[1].empty);
  CHECK(s.fraction[2].lower == 1.0);
  CHECK(s.fraction[2].p == doctest::Approx(0.1 + 1e-7));
  CHECK(s.effective == 2);
}

TEST_CASE("setup: clear errors for inconsistent options") {
  const auto psd = rare_top();
  SetupOptions o;
  o.n = 1000;
  SUBCASE("K/N outside (0, 1)") {
    o.active_share = 1.2;
    CHECK(throws_mentioning(psd, o, "--active-share"));
    o.active_share = 0.0;
    CHECK(throws_mentioning(psd, o, "--active-share"));
  }
  SUBCASE("β ≤ 0") {
    o.beta = 0.0;
    CHECK(throws_mentioning(psd, o, "--beta"));
  }
  SUBCASE("N < 2") {
    o.n = 1;
    CHECK(throws_mentioning(psd, o, "--n"));
  }
  SUBCASE("boundaries") {
    o.boundaries = {2.0, 1.5};
    CHECK(throws_mentioning(psd, o, "increase"));
    o.boundaries = {9.0};
    CHECK(throws_mentioning(psd, o, "largest diameter"));
    o.boundaries = {2.0};
    o.fractions = 3;
    CHECK(throws_mentioning(psd, o, "--boundaries"));
  }
  SUBCASE("ρ < 1, equal weight without m") {
    o.boundary_ratio = 0.5;
    CHECK(throws_mentioning(psd, o, "--boundary-ratio"));
    o.boundary_ratio.reset();
    o.equal_weight = true;
    CHECK(throws_mentioning(psd, o, "--fractions"));
  }
}

TEST_CASE("setup: shares of a four-decade tail keep their precision") {
  // p(τ) ~ 1e-15: F(t) = 1 − r cannot be resolved near 1 in double; survival sums can.
  const auto psd = psd_of({1, 10, 100, 1000}, {1.0, 1e-5, 1e-10, 1e-15});
  SetupOptions o;
  o.n = 1000;
  o.active_share = 0.9;
  o.no_boundary = true;
  const Setup s = make_setup(psd, o);
  // 1 + ⌈ln(1e-12)/ln(0.1)⌉ = 13 fractions: t_i jumps at the classes 1, 10, 100
  CHECK(s.fractions == fractions_for(1000 * psd.largest_probability(), 1.0, 0.9));
  CHECK(s.effective == 4);
  double total = 0;
  for (const auto* f : s.nonempty()) total += f->p;
  CHECK(total == doctest::Approx(1.0));
  CHECK(s.nonempty().back()->p == doctest::Approx(psd.largest_probability()).epsilon(1e-12));
  CHECK(s.nonempty()[2]->p == doctest::Approx(psd.probability[2]).epsilon(1e-12));
}
