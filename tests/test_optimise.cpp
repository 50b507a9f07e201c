// The optimiser's layers alone (docs/optimise.md): the share space and its checks, the lattice,
// the response surface, and the search driven by fake evaluations with a known optimum.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <random>
#include <stdexcept>
#include <string>

#include "io/mixture_file.hpp"
#include "optimise/gaussian_process.hpp"
#include "optimise/response_surface.hpp"
#include "optimise/search.hpp"
#include "optimise/share_space.hpp"

using namespace resos;
using namespace resos::optimise;

namespace {

// Three components by volume, each one discrete size.
Mixture three_components() {
  return io::parse_mixture(R"(
name = "three"
share_basis = "volume"
[[component]]
name = "fine"
share = 20
psd = { type = "discrete", diameters = [1], shares = [100] }
[[component]]
name = "middle"
share = 30
psd = { type = "discrete", diameters = [3], shares = [100] }
[[component]]
name = "coarse"
share = 50
psd = { type = "discrete", diameters = [9], shares = [100] }
)",
                           "three.toml");
}

std::string error_of(const Mixture& m, const ShareSpaceRequest& r) {
  try {
    (void)make_share_space(m, r);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

// A concave quadratic with its maximum `top` at `at` (shares of three members, Σ = 100).
double bowl(const Shares& s, const Shares& at, double top) {
  double d = 0;
  for (std::size_t k = 0; k < s.size(); ++k) d += (s[k] - at[k]) * (s[k] - at[k]);
  return top - 1e-5 * d;
}

Evaluation fake_estimate(const Shares& s, const Shares& at) {
  Evaluation e;
  e.density = bowl(s, at, 0.8);
  e.standard_error = 1e-4;
  e.seconds = 1;
  return e;
}

}  // namespace

TEST_CASE("optimise: the share space varies the named components and keeps the rest in ratio, or fixed") {
  const Mixture m = three_components();
  const ShareSpace all = make_share_space(m, {});
  CHECK(all.members.size() == 3);
  CHECK(all.dimension() == 2);
  CHECK(all.total == doctest::Approx(100));

  ShareSpaceRequest two;
  two.vary = {"fine", "coarse"};
  const ShareSpace rest = make_share_space(m, two);
  REQUIRE(rest.members.size() == 3);  // fine, coarse and the rest (middle)
  CHECK(rest.members[2].name == "rest (middle)");
  const Mixture moved = with_shares(m, rest, {10, 60, 30});
  CHECK(moved.components[0].share == doctest::Approx(10));
  CHECK(moved.components[1].share == doctest::Approx(30));
  CHECK(moved.components[2].share == doctest::Approx(60));

  two.fixed = true;
  const ShareSpace fixed = make_share_space(m, two);
  CHECK(fixed.members.size() == 2);
  CHECK(fixed.total == doctest::Approx(70));
  const Mixture f = with_shares(m, fixed, {35, 35});
  CHECK(f.components[1].share == doctest::Approx(30));
  CHECK(candidate_mixture(m, fixed, {0, 70}).components.size() == 2);  // the zero share dropped
}

TEST_CASE("optimise: bad requests name the option") {
  const Mixture m = three_components();
  ShareSpaceRequest r;
  r.vary = {"sand"};
  CHECK(error_of(m, r).starts_with("--vary sand: the mixture has no component of that name"));
  r.vary = {"fine"};
  CHECK(error_of(m, r).starts_with("--vary: at least two components must vary"));
  r.vary = {};
  r.bounds = {{"fine", {60, 100}}, {"middle", {60, 100}}};
  CHECK(error_of(m, r).starts_with("--bounds: the varied shares cannot sum to 100 %"));
  r.bounds = {{"gravel", {0, 10}}};
  CHECK(error_of(m, r).starts_with("--bounds gravel:"));
  CHECK_THROWS_WITH_AS(parse_bounds("fine=-5:20"), doctest::Contains("--bounds fine=-5:20: a bound must lie within 0–100"), std::invalid_argument);
  CHECK_THROWS_WITH_AS(parse_bounds("fine=5:120"), doctest::Contains("within 0–100"), std::invalid_argument);
  CHECK_THROWS_WITH_AS(parse_bounds("fine=30:20"), doctest::Contains("exceeds"), std::invalid_argument);
  CHECK_THROWS_WITH_AS(parse_bounds("fine"), doctest::Contains("NAME=LO:HI"), std::invalid_argument);
  const auto [name, b] = parse_bounds("fine=10:40");
  CHECK(name == "fine");
  CHECK(b.lo == 10);
  CHECK(b.hi == 40);
}

TEST_CASE("optimise: the lattice holds every composition within the bounds") {
  const Mixture m = three_components();
  ShareSpaceRequest r;
  CHECK(lattice(make_share_space(m, r), 10).size() == 66);  // C(12, 2)
  r.bounds = {{"fine", {10, 30}}};
  const std::vector<Shares> points = lattice(make_share_space(m, r), 10);
  CHECK(points.size() == 10 + 9 + 8);
  for (const Shares& s : points) {
    CHECK(s[0] >= 10 - 1e-9);
    CHECK(s[0] <= 30 + 1e-9);
    CHECK(s[0] + s[1] + s[2] == doctest::Approx(100));
  }
  CHECK(lattice_steps(make_share_space(m, {})) == 100);
}

TEST_CASE("optimise: the response surface recovers a quadratic from its values") {
  const Mixture m = three_components();
  const ShareSpace space = make_share_space(m, {});
  std::vector<SurfacePoint> points;
  for (const Shares& s : lattice(space, 5)) points.push_back({s, bowl(s, {30, 50, 20}, 0.8)});
  const auto surface = fit_surface(points, space.total);
  REQUIRE(surface);
  CHECK((*surface)({30, 50, 20}) == doctest::Approx(0.8).epsilon(1e-12));
  CHECK((*surface)({10, 10, 80}) == doctest::Approx(bowl({10, 10, 80}, {30, 50, 20}, 0.8)).epsilon(1e-12));
  CHECK(surface->residual < 1e-12);
  points.resize(5);  // fewer points than the six terms
  CHECK_FALSE(fit_surface(points, space.total));
}

TEST_CASE("optimise: the search finds a known optimum that the surrogate misplaces") {
  const Mixture m = three_components();
  const ShareSpace space = make_share_space(m, {});
  const Shares truth{30, 50, 20};
  const Surrogate surrogate = [](const Shares& s) { return bowl(s, {40, 40, 20}, 0.75); };  // 10 points off
  const Evaluate evaluate = [&](const Shares& s) { return fake_estimate(s, truth); };
  SearchOptions o;
  o.evaluations = 30;
  const SearchResult r = search(space, surrogate, evaluate, o);
  CHECK(r.surrogate.optimum == Shares{40, 40, 20});
  CHECK(r.evaluations.size() >= 7);  // the design: CPM's optimum and six neighbours
  CHECK(r.evaluations[0].stage == "design");
  CHECK(distance(r.optimum, truth) <= 1.0 + 1e-9);
  CHECK(r.density == doctest::Approx(0.8).epsilon(1e-6));
  CHECK(r.cpm_at_optimum == doctest::Approx(surrogate(r.optimum)));
  CHECK(r.stopped == "converged");
  for (std::size_t k = 0; k < 3; ++k) {  // the optimum lies in its own range, and the range is narrow
    CHECK(r.range[k].lo <= r.optimum[k]);
    CHECK(r.range[k].hi >= r.optimum[k]);
    CHECK(r.range[k].hi - r.range[k].lo <= 10);
  }
}

TEST_CASE("optimise: two members, bounds, the evaluation cap and the time budget") {
  const Mixture m = three_components();
  ShareSpaceRequest req;
  req.vary = {"fine", "coarse"};
  req.fixed = true;  // middle keeps 30: fine + coarse = 70
  req.bounds = {{"fine", {5, 50}}};
  const ShareSpace space = make_share_space(m, req);
  const Shares truth{25, 45};
  const Surrogate surrogate = [](const Shares& s) { return bowl(s, {50, 20}, 0.7); };  // at the bound
  const Evaluate evaluate = [&](const Shares& s) { return fake_estimate(s, truth); };
  const SearchResult r = search(space, surrogate, evaluate, {});
  CHECK(static_cast<int>(r.evaluations.size()) <= default_evaluations(1));
  for (const Evaluation& e : r.evaluations) CHECK(within_bounds(space, e.shares));
  CHECK(std::abs(r.optimum[0] - 25) <= 1.5);

  SearchOptions capped;
  capped.evaluations = 2;
  CHECK(search(space, surrogate, evaluate, capped).evaluations.size() == 2);
  CHECK(search(space, surrogate, evaluate, capped).stopped == "evaluations");

  double clock = 0;  // each evaluation takes 10 s of a fake clock; the budget of 25 s allows three
  SearchOptions budget;
  budget.budget_seconds = 25;
  budget.evaluations = 100;
  budget.elapsed = [&clock] { return clock; };
  const Evaluate slow = [&](const Shares& s) { clock += 10; return fake_estimate(s, truth); };
  const SearchResult b = search(space, surrogate, slow, budget);
  CHECK(b.evaluations.size() == 3);
  CHECK(b.stopped == "budget");
}

TEST_CASE("optimise: --grid evaluates the whole lattice and fits the surface near the best") {
  const Mixture m = three_components();
  ShareSpaceRequest req;
  req.vary = {"fine", "coarse"};
  req.fixed = true;
  const ShareSpace space = make_share_space(m, req);
  SearchOptions o;
  o.grid_steps = 7;  // 10 % steps of 70
  o.steps = 70;
  o.evaluations = 1000;
  const SearchResult r = search(space, [](const Shares&) { return 0.7; }, [](const Shares& s) { return fake_estimate(s, {20, 50}); }, o);
  CHECK(r.evaluations.size() == 8);
  CHECK(r.stopped == "grid");
  CHECK(r.from_surface);
  CHECK(distance(r.optimum, {20, 50}) <= 1 + 1e-9);
}

TEST_CASE("optimise: the Gaussian process reproduces its observations within the nugget, and is surest there") {
  const Mixture m = three_components();
  const ShareSpace space = make_share_space(m, {});
  std::mt19937_64 rng(7);
  std::normal_distribution<double> noise(0.0, 1e-3);
  std::vector<Observation> obs;
  for (const Shares& s : lattice(space, 4)) obs.push_back({s, bowl(s, {30, 50, 20}, 0.8) + noise(rng), 1e-6});
  const auto gp = fit_gaussian_process(obs, space.total);
  REQUIRE(gp);
  for (const Observation& o : obs) {
    const Posterior p = (*gp)(o.shares);
    CHECK(std::abs(p.mean - o.density) <= 3e-3);  // three of the nugget's standard deviations
    CHECK(p.variance <= o.noise_variance);        // an observation leaves at most its own noise
    CHECK(p.variance < gp->signal_variance / 10);
  }
  const Shares between{37.5, 37.5, 25};  // halfway between lattice points: the process is less sure
  CHECK((*gp)(between).variance > (*gp)(obs[1].shares).variance);
  CHECK(std::abs((*gp)(between).mean - bowl(between, {30, 50, 20}, 0.8)) <= 5e-3);
  // A tiny nugget makes the process pass through its points.
  for (Observation& o : obs) o.noise_variance = 1e-12;
  const auto exact = fit_gaussian_process(obs, space.total);
  REQUIRE(exact);
  for (const Observation& o : obs) CHECK((*exact)(o.shares).mean == doctest::Approx(o.density).epsilon(1e-5));
  CHECK(expected_improvement({0.8, 0.0}, 0.7) == doctest::Approx(0.1));
  CHECK(expected_improvement({0.7, 1e-4}, 0.7) == doctest::Approx(1e-2 / std::sqrt(2 * 3.14159265358979)).epsilon(1e-6));
  const std::vector<double> n = nuggets({1e-3, 1e-4, std::nan("")}, 0.5);
  CHECK(n[0] == doctest::Approx(1e-6));
  CHECK(n[1] == doctest::Approx(std::pow(5.5e-4, 2) / 4));  // at least a quarter of the median's square
  CHECK(n[2] == doctest::Approx(std::pow(5.5e-4, 2)));
}

namespace {

// An estimate with Gaussian noise of `sd` from a fixed-seed generator, reported with SE = sd.
Evaluate noisy_estimate(const std::function<double(const Shares&)>& truth, double sd, std::mt19937_64& rng) {
  return [truth, sd, &rng](const Shares& s) {
    Evaluation e;
    e.density = truth(s) + std::normal_distribution<double>(0.0, sd)(rng);
    e.standard_error = sd;
    return e;
  };
}

}  // namespace

TEST_CASE("optimise: the bayes search finds the optimum of a noisy quadratic and of a kinked peak in a fixed budget") {
  const Mixture m = three_components();
  const ShareSpace space = make_share_space(m, {});
  SearchOptions o;
  o.method = Method::bayes;
  o.evaluations = 16;
  std::mt19937_64 rng(11);
  const Shares truth{30, 50, 20};
  const auto quadratic = [&](const Shares& s) { return bowl(s, truth, 0.8); };
  const SearchResult r = search(space, [](const Shares& s) { return bowl(s, {40, 40, 20}, 0.75); }, noisy_estimate(quadratic, 2e-4, rng), o);
  CHECK(r.method == Method::bayes);
  CHECK(r.process);
  CHECK(r.evaluations.back().stage == "bayes");
  CHECK(distance(r.optimum, truth) <= 4 + 1e-9);
  CHECK(r.density == doctest::Approx(0.8).epsilon(1e-3));
  for (std::size_t k = 0; k < 3; ++k) CHECK((r.range[k].lo <= truth[k] && r.range[k].hi >= truth[k]));

  ShareSpaceRequest req;
  req.vary = {"fine", "coarse"};
  req.fixed = true;  // fine + coarse = 70; the kink at coarse 45
  const ShareSpace pair = make_share_space(m, req);
  const auto kinked = [](const Shares& s) { return 0.78 - 0.0011 * std::max(0.0, 45 - s[1]) - 0.0028 * std::max(0.0, s[1] - 45); };
  o.evaluations = 11;
  const SearchResult k = search(pair, [](const Shares& s) { return bowl(s, {30, 40}, 0.8); }, noisy_estimate(kinked, 5e-4, rng), o);
  CHECK(std::abs(k.optimum[1] - 45) <= 2 + 1e-9);
  CHECK(k.range[1].lo <= 45);
  CHECK(k.range[1].hi >= 45);
  CHECK_THROWS_WITH_AS(parse_method("kriging"), doctest::Contains("--method kriging"), std::invalid_argument);
}

TEST_CASE("optimise: the bayes search stays within twice the spread of its best evaluation, and spends nothing on the corners") {
  const Mixture m = three_components();
  const ShareSpace space = make_share_space(m, {});
  SearchOptions o;
  o.method = Method::bayes;
  o.evaluations = 14;
  std::mt19937_64 rng(5);
  const Shares truth{30, 0, 70};  // a ridge along the fine–coarse edge, kinked at 70 % coarse
  const auto ridge = [](const Shares& s) { return 0.78 - 0.0011 * std::max(0.0, 70 - s[2]) - 0.0028 * std::max(0.0, s[2] - 70) - 0.0006 * s[1]; };
  const SearchResult r = search(space, [](const Shares& s) { return bowl(s, {23, 13, 64}, 0.8); }, noisy_estimate(ridge, 1e-3, rng), o);
  REQUIRE(r.evaluations.size() > 7);
  for (std::size_t k = 7; k < r.evaluations.size(); ++k) {  // after the first design
    const Evaluation& e = r.evaluations[k];
    CHECK(e.stage == "bayes");
    for (double share : e.shares) CHECK(share < 90);  // one size alone is what the process knew least
    std::vector<Evaluation> before(r.evaluations.begin(), r.evaluations.begin() + static_cast<std::ptrdiff_t>(k));
    const auto best = std::max_element(before.begin(), before.end(), [](const Evaluation& a, const Evaluation& b) { return a.density < b.density; });
    CHECK(distance(e.shares, best->shares) <= 2 * o.spread + 1e-9);
  }
  CHECK(distance(r.optimum, truth) <= 6 + 1e-9);
}

TEST_CASE("optimise: the optimum's standard error is floored at half the median one, so chance agreement gives no point range") {
  const Mixture m = three_components();
  const ShareSpace space = make_share_space(m, {});
  SearchResult r;
  r.steps = 1;
  const auto add = [&](Shares s, double density, double se) {
    Evaluation e;
    e.shares = std::move(s);
    e.density = density;
    e.standard_error = se;
    r.evaluations.push_back(e);
  };
  // Too few points for a surface: the optimum is the best evaluation, whose two repetitions
  // agreed to 10^-6 by chance while the others' SEs are 1–2·10^-3 (median 10^-3).
  add({30, 10, 60}, 0.8000, 1e-6);
  add({32, 8, 60}, 0.7997, 1e-3);
  add({20, 20, 60}, 0.7900, 1e-3);
  add({40, 0, 60}, 0.7950, 2e-3);
  conclude(r, space, [](const Shares&) { return 0.7; });
  CHECK_FALSE(r.from_surface);
  CHECK(r.density == doctest::Approx(0.8));
  CHECK(r.standard_error == doctest::Approx(5e-4));  // max(10^-6, 10^-3 / 2)
  REQUIRE(r.range.size() == 3);
  CHECK(r.range[0].lo == doctest::Approx(30));  // the second evaluation is within 5·10^-4
  CHECK(r.range[0].hi == doctest::Approx(32));
  CHECK(r.range[1].lo == doctest::Approx(8));
  CHECK(r.range[1].hi == doctest::Approx(10));

  // An SE above the floor is kept as it is.
  r.evaluations[0].standard_error = 3e-3;
  conclude(r, space, [](const Shares&) { return 0.7; });
  CHECK(r.standard_error == doctest::Approx(3e-3));
}
