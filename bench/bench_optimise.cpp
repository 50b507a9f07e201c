// bench_optimise: the search strategies of resos optimise (docs/optimise.md, "Search") against
// synthetic "true" density surfaces, without packing. The truths are taken from measured data:
// the two glass-bead pairs' 10 % grids (results/optimise-bidisperse{1,2}-grid.json), interpolated
// linearly (a kinked peak), with their measured standard errors and CPM curves; and a ternary
// surface with a sharp ridge along the binary edge like the Tridisperse results. Each evaluation
// draws R = 2 noisy repetitions; for every strategy and budget K over many seeds it reports the
// error of the reported optimum's share, the regret in true density, the bias of the reported
// density, and how often the reported range (within one standard error) holds the true optimum.
// Strategies: the response surface, the same with the best evaluation reported where it beats
// the surface by more than its standard error (the remedy for a rounded kink), and the Gaussian
// process with expected improvement. The noise is independent between candidates (no common
// random numbers), which is the harder case for both.
//
//   build/bench/bench_optimise [SEEDS] [RESULTS_DIR]   (default 200, bench/results of the tree)
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include "io/json_file.hpp"
#include "optimise/search.hpp"

namespace {

using namespace resos::optimise;
namespace fs = std::filesystem;

constexpr int repetitions = 2;  // resos optimise's default --repeat

struct Truth {
  std::string name;
  ShareSpace space;
  std::function<double(const Shares&)> density;
  std::function<double(const Shares&)> sigma;  // one repetition's standard deviation
  Surrogate cpm;
  Shares optimum;
  double top = 0;
};

ShareSpace simplex(int members) {
  ShareSpace s;
  for (int k = 0; k < members; ++k) s.members.push_back({std::string(1, static_cast<char>('A' + k)), {k}, {1.0}, {0, 100}});
  s.fixed.assign(static_cast<std::size_t>(members), 0.0);
  return s;
}

// Linear interpolation in the second member's share through (x, y), x ascending.
std::function<double(const Shares&)> piecewise_linear(std::vector<double> x, std::vector<double> y) {
  return [x, y](const Shares& s) {
    const double c = s[1];
    const auto hi = std::upper_bound(x.begin(), x.end(), c);
    if (hi == x.begin()) return y.front();
    if (hi == x.end()) return y.back();
    const std::size_t k = static_cast<std::size_t>(hi - x.begin());
    const double t = (c - x[k - 1]) / (x[k] - x[k - 1]);
    return y[k - 1] + t * (y[k] - y[k - 1]);
  };
}

// A pair's truth: its grid's RESOS points (densities, SE·√3 as one repetition's σ) and CPM curve.
Truth pair_truth(const fs::path& file, const std::string& name) {
  const nlohmann::json j = resos::io::read_json_file(file);
  std::vector<std::pair<double, std::pair<double, double>>> grid;
  for (const auto& e : j.at("evaluations")) grid.push_back({e.at("shares")[1].get<double>(), {e.at("density").get<double>(), e.at("standard_error").get<double>()}});
  std::sort(grid.begin(), grid.end());
  std::vector<double> x, y, sd, cx, cy;
  for (const auto& [c, v] : grid) x.push_back(c), y.push_back(v.first), sd.push_back(v.second * std::sqrt(3.0));
  std::vector<std::pair<double, double>> cpm;
  for (const auto& p : j.at("surrogate").at("points")) cpm.push_back({p.at("shares")[1].get<double>(), p.at("density").get<double>()});
  std::sort(cpm.begin(), cpm.end());
  for (const auto& [c, v] : cpm) cx.push_back(c), cy.push_back(v);
  Truth t{name, simplex(2), piecewise_linear(x, y), piecewise_linear(x, sd), piecewise_linear(cx, cy), {}, 0};
  const std::size_t best = static_cast<std::size_t>(std::max_element(y.begin(), y.end()) - y.begin());
  t.optimum = {100 - x[best], x[best]}, t.top = y[best];
  return t;
}

// Fine / middle / coarse: densest on the fine–coarse edge at 25 / 0 / 75, the coarse share of the
// kink moving as the middle size replaces beads; slopes like the Tridisperse search's evaluations.
Truth ridge_truth() {
  Truth t{"ternary ridge", simplex(3), nullptr, nullptr, nullptr, {25, 0, 75}, 0.782};
  t.density = [](const Shares& s) {
    const double peak = 75 - 0.5 * s[1];
    return 0.782 - 0.0011 * std::max(0.0, peak - s[2]) - 0.0028 * std::max(0.0, s[2] - peak) - 0.0006 * s[1];
  };
  t.sigma = [](const Shares&) { return 0.0015; };
  t.cpm = [](const Shares& s) {  // CPM's smooth maximum where CPM put it, 23 / 13 / 64
    return 0.799 - 2e-5 * ((s[0] - 23) * (s[0] - 23) + (s[1] - 13) * (s[1] - 13) + (s[2] - 64) * (s[2] - 64));
  };
  return t;
}

// An estimate of R noisy repetitions: their mean and s/√R.
Evaluate noisy(const Truth& t, std::mt19937_64& rng) {
  return [&t, &rng](const Shares& s) {
    std::normal_distribution<double> noise(0.0, t.sigma(s));
    double sum = 0, squares = 0;
    std::vector<double> x(repetitions);
    for (double& v : x) v = t.density(s) + noise(rng), sum += v;
    const double mean = sum / repetitions;
    for (double v : x) squares += (v - mean) * (v - mean);
    Evaluation e;
    e.density = mean;
    e.standard_error = std::sqrt(squares / (repetitions - 1) / repetitions);
    return e;
  };
}

struct Reported {
  Shares optimum;
  double density = 0;  // what the strategy says the optimum's density is
  std::vector<ShareRange> range;
};

// The remedy for a rounded kink: the best evaluation when it beats the surface's optimum by more
// than its standard error, with the evaluations within one standard error of it as its range.
Reported best_when_above_surface(const SearchResult& r) {
  const Evaluation& best = *std::max_element(r.evaluations.begin(), r.evaluations.end(), [](const Evaluation& a, const Evaluation& b) { return a.density < b.density; });
  if (!(best.density - r.density > best.standard_error)) return {r.optimum, r.density, r.range};
  Reported out{best.shares, best.density, std::vector<ShareRange>(best.shares.size(), ShareRange{1e300, -1e300})};
  for (const Evaluation& e : r.evaluations)
    if (e.density >= best.density - best.standard_error)
      for (std::size_t k = 0; k < e.shares.size(); ++k) out.range[k].lo = std::min(out.range[k].lo, e.shares[k]), out.range[k].hi = std::max(out.range[k].hi, e.shares[k]);
  return out;
}

struct Tally {
  std::vector<double> share_error, regret, bias;
  int covered = 0, evaluations = 0;
  void add(const Truth& t, const Reported& r, std::size_t used) {
    share_error.push_back(distance(r.optimum, t.optimum));
    regret.push_back(t.top - t.density(r.optimum));
    bias.push_back(r.density - t.density(r.optimum));
    bool inside = true;
    for (std::size_t k = 0; k < t.optimum.size(); ++k) inside = inside && r.range[k].lo <= t.optimum[k] + 1e-9 && r.range[k].hi >= t.optimum[k] - 1e-9;
    covered += inside ? 1 : 0;
    evaluations += static_cast<int>(used);
  }
};

double mean_of(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return s / static_cast<double>(v.size());
}

double quantile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(q * static_cast<double>(v.size() - 1))];
}

void print_row(const Truth& t, const char* strategy, int k, const Tally& a, int seeds) {
  std::printf("| %s | %s | %d | %.1f | %.2f | %.1f | %.3f | %.3f | %+.3f | %.0f %% |\n", t.name.c_str(), strategy, k, static_cast<double>(a.evaluations) / seeds,
              mean_of(a.share_error), quantile(a.share_error, 0.9), 100 * mean_of(a.regret), 100 * quantile(a.regret, 0.9), 100 * mean_of(a.bias),
              100.0 * a.covered / seeds);
  std::fflush(stdout);
}

// Every strategy at budget K over `seeds` seeds of the noise (the same draws for each strategy).
void compare(const Truth& t, int k, int seeds) {
  Tally surface, remedy, bayes;
  for (int seed = 0; seed < seeds; ++seed) {
    SearchOptions o;
    o.evaluations = k;
    std::mt19937_64 rng(static_cast<std::uint64_t>(seed) + 1);
    const SearchResult s = search(t.space, t.cpm, noisy(t, rng), o);
    surface.add(t, {s.optimum, s.density, s.range}, s.evaluations.size());
    remedy.add(t, best_when_above_surface(s), s.evaluations.size());
    o.method = Method::bayes;
    rng.seed(static_cast<std::uint64_t>(seed) + 1);
    const SearchResult b = search(t.space, t.cpm, noisy(t, rng), o);
    bayes.add(t, {b.optimum, b.density, b.range}, b.evaluations.size());
  }
  print_row(t, "surface", k, surface, seeds);
  print_row(t, "surface, best if above", k, remedy, seeds);
  print_row(t, "bayes", k, bayes, seeds);
}

}  // namespace

int main(int argc, char** argv) {
  const int seeds = argc > 1 ? std::stoi(argv[1]) : 200;
  const fs::path results = argc > 2 ? fs::path(argv[2]) : fs::path(__FILE__).parent_path() / "results";
  const std::vector<Truth> truths = {pair_truth(results / "optimise-bidisperse1-grid.json", "0.444 + 1.552 mm"),
                                     pair_truth(results / "optimise-bidisperse2-grid.json", "0.94 + 6.003 mm"), ridge_truth()};
  std::printf("%d seeds, R = %d per evaluation; share error: largest member difference (points of share); regret and bias in density points\n\n", seeds,
              repetitions);
  std::printf("| truth | strategy | K | evaluations used | share error mean | share error 90 %% | regret mean | regret 90 %% | density bias | range holds the optimum |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|\n");
  for (const Truth& t : truths)
    for (int k : {6, 8, 11, 16}) compare(t, k, seeds);
  return 0;
}
