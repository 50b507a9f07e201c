// Systematic sampling of one fraction (docs/method.md §3): active counts within 1 of N·R_i, their
// mean over ξ equal to N·R_i, every interval's count within 1 of its expectation.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <set>

#include "resos/fraction_sample.hpp"
#include "resos/number_distribution.hpp"
#include "resos/sampling.hpp"
#include "resos/setup.hpp"

using namespace resos;

namespace {

NumberDistribution five_classes() { return make_number_distribution({0.5, 1, 2, 4, 8}, {0.4, 0.3, 0.15, 0.1, 0.05}); }

// Fraction 2 of a setup with windows reaching T: (t_1, t_2] active, larger boundary spheres.
Setup windowed(const NumberDistribution& psd, std::size_t n) {
  SetupOptions o;
  o.n = n;
  o.boundaries = {0.5, 1.0, 2.0};
  o.boundary_ratio = std::numeric_limits<double>::infinity();
  return make_setup(psd, o);
}

}  // namespace

TEST_CASE("sampling: active count within 1 of N·R_i for many ξ, mean equal to N·R_i") {
  const auto psd = five_classes();
  for (std::size_t n : {7u, 100u, 1001u}) {
    const Setup s = windowed(psd, n);
    for (const auto* f : s.nonempty()) {
      CAPTURE(n);
      CAPTURE(f->index);
      const double expected = static_cast<double>(n) * f->active_share;  // N·R_i
      const int grid = 2000;
      double mean = 0;
      for (int k = 0; k < grid; ++k) {
        const double u = (k + 0.5) / grid;
        const FractionSample z = make_fraction_sample(psd, *f, n, u);
        CHECK(std::abs(static_cast<double>(z.active_count) - expected) < 1.0);
        mean += static_cast<double>(z.active_count) / grid;
      }
      CHECK(mean == doctest::Approx(expected).epsilon(1e-3));
    }
  }
}

TEST_CASE("sampling: the count in any interval is within 1 of its expectation") {
  const auto psd = five_classes();
  const std::size_t n = 333;
  const Setup s = windowed(psd, n);
  const auto& f = *s.nonempty().front();  // (0, 0.5], window to T: every class
  for (double u : {1e-9, 0.1, 0.37, 0.5, 0.999, 1.0}) {
    const FractionSample z = make_fraction_sample(psd, f, n, u);
    CHECK(std::is_sorted(z.diameter.begin(), z.diameter.end()));
    for (std::size_t a = 0; a < psd.size(); ++a)
      for (std::size_t b = a; b < psd.size(); ++b) {
        const double lo = psd.diameter[a], hi = psd.diameter[b];
        double share = 0;
        for (std::size_t k = a; k <= b; ++k) share += psd.probability[k];
        const auto count = std::count_if(z.diameter.begin(), z.diameter.end(), [&](double d) { return d >= lo && d <= hi; });
        CAPTURE(u);
        CAPTURE(lo);
        CAPTURE(hi);
        CHECK(std::abs(static_cast<double>(count) - static_cast<double>(n) * share) < 1.0);
      }
  }
}

TEST_CASE("sampling: active flags, volumes and the offsets") {
  const auto psd = five_classes();
  const std::size_t n = 500;
  const Setup s = windowed(psd, n);
  const auto& f = *s.nonempty()[1];  // (0.5, 1]
  const FractionSample z = make_fraction_sample(psd, f, n, 0.42);
  double va = 0, vb = 0;
  std::size_t active = 0;
  for (std::size_t j = 0; j < n; ++j) {
    CHECK(z.diameter[j] > f.lower);
    CHECK((z.active[j] == 1) == (z.diameter[j] <= f.upper));
    const double v = std::numbers::pi / 6 * std::pow(z.diameter[j], 3);
    (z.active[j] ? va : vb) += v;
    active += z.active[j];
  }
  CHECK(z.active_count == active);
  CHECK(z.boundary_count() == n - active);
  CHECK(z.v_active == doctest::Approx(va));
  CHECK(z.v_boundary == doctest::Approx(vb));

  // the same sample as the global formula z_j = F⁻¹(ξ + j·ε) over (F(t_{i−1}), 1]
  const auto global = systematic_sample(psd, psd.cdf(f.lower), 1.0, n, 0.42);
  CHECK(global == z.diameter);

  // offsets: in (0, 1], fixed by (seed, repetition, fraction), different across them
  std::set<double> seen;
  for (int r = 0; r < 5; ++r)
    for (int i = 1; i <= 5; ++i) {
      const double u = sampling_offset(7, r, i);
      CHECK(u > 0.0);
      CHECK(u <= 1.0);
      CHECK(u == sampling_offset(7, r, i));
      seen.insert(u);
    }
  CHECK(seen.size() == 25);
  CHECK(sampling_offset(7, 0, 1) != sampling_offset(8, 0, 1));
  CHECK(packing_seed(7, 0, 1) != packing_seed(7, 0, 2));
}

TEST_CASE("sampling: coarse fractions of a four-decade PSD are sampled exactly") {
  // 1 − F(10) = 2e-15: ε = 2e-18 is below double resolution near 1 for the global formula.
  const auto psd = make_number_distribution({1, 100, 1000}, {1.0, 1e-15, 1e-15});
  SetupOptions o;
  o.n = 1000;
  o.boundaries = {1.0, 100.0};
  o.boundary_ratio = std::numeric_limits<double>::infinity();
  o.dmax_over_l_limit = 10;  // accept the window: this test is about counts
  const Setup s = make_setup(psd, o);
  const auto& f = *s.nonempty()[1];  // (1, 100], boundary spheres of 1000
  CHECK(f.active_share == doctest::Approx(0.5));
  const FractionSample z = make_fraction_sample(psd, f, 1000, 0.3);
  CHECK(z.active_count == 500);
  CHECK(z.boundary_count() == 500);
  CHECK(z.diameter.front() == 100.0);
  CHECK(z.diameter.back() == 1000.0);
}
