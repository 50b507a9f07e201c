// The recursion, weights, skip and abort rules (docs/method.md §4–§5) on known values.
#include <doctest/doctest.h>

#include <stdexcept>
#include <vector>

#include "resos/recursion.hpp"

using namespace resos;

TEST_CASE("recursion: weights and the terms of one fraction") {
  CHECK(fraction_weight(0.3, 150) == doctest::Approx(0.002));
  CHECK_THROWS_AS((void)fraction_weight(0.3, 0), std::invalid_argument);
  // V_act = 10, V_bnd = 5, C(z) = 30, p = 0.2, L = 100: w = 0.002
  const FractionTerms t = fraction_terms(0.2, 100, 10.0, 5.0, 30.0);
  CHECK(t.weight == doctest::Approx(0.002));
  CHECK(t.volume == doctest::Approx(0.02));           // w·V_act
  CHECK(t.container == doctest::Approx(0.002 * 25));  // w·(C − V_bnd)
  CHECK(t.local_density == doctest::Approx(0.4));     // 10/25
  CHECK_THROWS_AS((void)fraction_terms(0.2, 100, 10.0, 5.0, 4.0), std::invalid_argument);
}

TEST_CASE("recursion: C_{1..i} = max(C_i⁺, C_{1..i−1} + V_i) and the branches") {
  // (V_i, C_i⁺): (1, 2), (0.5, 2.2), (3, 4)
  RecursionStep s1 = recursion_step(0.0, 1.0, 2.0);
  CHECK(s1.container == 2.0);
  CHECK(s1.branch == Branch::controlling);
  RecursionStep s2 = recursion_step(s1.container, 0.5, 2.2);  // A = 2.5 > 2.2
  CHECK(s2.threshold == 2.5);
  CHECK(s2.container == 2.5);
  CHECK(s2.branch == Branch::floating);
  RecursionStep s3 = recursion_step(s2.container, 3.0, 4.0);  // A = 5.5 > 4
  CHECK(s3.container == 5.5);
  CHECK(s3.branch == Branch::floating);
  CHECK(packing_estimate(4.5, s3.container) == doctest::Approx(4.5 / 5.5));

  // a coarse fraction whose voids hold the smaller ones: controlling
  const RecursionStep c = recursion_step(2.0, 0.5, 3.0);
  CHECK(c.container == 3.0);
  CHECK(c.branch == Branch::controlling);
  CHECK(std::string(to_string(c.branch)) == "controlling");

  const std::vector<FractionTerms> fr{{0, 1.0, 2.0, 0}, {0, 0.5, 3.0, 0}, {0, 0.25, 3.1, 0}};
  // C = 2 → max(3, 2.5) = 3 → max(3.1, 3.25) = 3.25; Φ̂ = 1.75/3.25
  CHECK(packing_estimate(fr) == doctest::Approx(1.75 / 3.25));

  const RecursionStep f = floating_step(3.0, 0.25);
  CHECK(f.container == 3.25);
  CHECK(f.branch == Branch::floating);
}

TEST_CASE("recursion: skip and abort thresholds (docs/method.md §5)") {
  // skip when A_i ≥ V_i/b
  CHECK(should_skip(2.5, 1.0, 0.4));
  CHECK_FALSE(should_skip(2.4, 1.0, 0.4));
  CHECK_FALSE(should_skip(100.0, 1.0, 0.0));  // b = 0: off

  // At the abort density the container gives exactly C_i⁺ = A_i.
  const double v_act = 2.0, v_bnd = 1.0, w = 0.01, a = 0.05;
  const double target = abort_density(v_act, v_bnd, a, w);
  CHECK(target == doctest::Approx(3.0 / (5.0 + 1.0)));
  const double c = (v_act + v_bnd) / target;
  CHECK(w * (c - v_bnd) == doctest::Approx(a));
  // denser than the target: C_i⁺ below A_i, so C_{1..i} = A_i
  const double denser = (v_act + v_bnd) / (target * 1.01);
  CHECK(w * (denser - v_bnd) < a);
}
