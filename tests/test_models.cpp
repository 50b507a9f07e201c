// Analytical packing models (models/models.hpp): identities on known values, limits, symmetry,
// curve shape, bad input, and the `resos models` command end to end.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "models/eigen_density.hpp"
#include "models/models.hpp"
#include "io/mixture_file.hpp"
#include "resos/mixture.hpp"
#include "tests/test_support.hpp"

using resos::models::evaluate_models;
using resos::models::ModelClass;
using resos::models::ModelOptions;
using resos::models::ModelResults;

namespace {

constexpr double inf = std::numeric_limits<double>::infinity();

ModelClass cls(double d, double y, double phi) {
  ModelClass c;
  c.diameter = c.upper = d;
  c.volume_fraction = y;
  c.eigen_density = phi;
  return c;
}

ModelResults eval(const std::vector<ModelClass>& c, double K = 9.0) {
  ModelOptions o;
  o.compaction_index = K;
  return evaluate_models(c, o);
}

std::string run_command(const std::string& command, int& status) {
  // A folder of its own: ctest runs the test cases in parallel processes.
  const resos_test::TempDir scratch("models_out");
  const std::string out_file = (scratch.path / "out.txt").string();
  status = std::system((command + " > " + out_file + " 2>&1").c_str());
  return resos_test::read_text(out_file);
}

}  // namespace

TEST_CASE("models: monosize identities") {
  for (double K : {4.1, 9.0, 100.0}) {
    const ModelResults r = eval({cls(1.0, 1.0, 0.64)}, K);
    // eigen-density measured at K → β = φ(1 + 1/K) → CPM φ = βK/(K + 1) = the eigen-density
    CHECK(r.classes[0].beta == doctest::Approx(0.64 * (1 + 1 / K)).epsilon(1e-14));
    CHECK(r.cpm == doctest::Approx(r.classes[0].beta * K / (K + 1)).epsilon(1e-12));
    CHECK(r.cpm == doctest::Approx(0.64).epsilon(1e-12));
    CHECK(r.cpm_virtual == doctest::Approx(0.64 * (1 + 1 / K)).epsilon(1e-14));
    CHECK(r.lpdm == doctest::Approx(0.64).epsilon(1e-14));
    CHECK(r.lmpm == doctest::Approx(0.64).epsilon(1e-14));
    CHECK(r.toufar == doctest::Approx(0.64).epsilon(1e-14));
    CHECK(r.toufar_modified == doctest::Approx(0.64).epsilon(1e-14));
  }
  // The solver alone: one class of virtual density β packs to βK/(K + 1).
  for (double K : {0.5, 4.1, 9.0, 1e6})
    CHECK(resos::models::cpm_packing_density({1.0}, {0.7}, {0.7}, K) == doctest::Approx(0.7 * K / (K + 1)).epsilon(1e-12));
  const ModelResults v = eval({cls(1.0, 1.0, 0.64)}, inf);
  CHECK(v.cpm == 0.64);
  CHECK(v.cpm_virtual == 0.64);
  CHECK(v.classes[0].beta == 0.64);
}

TEST_CASE("models: CPM solution satisfies K = sum (y_i/beta_i)/(1/phi - 1/gamma_i)") {
  const std::vector<ModelClass> c = {cls(10, 0.3, 0.6), cls(3, 0.25, 0.63), cls(1, 0.25, 0.64), cls(0.2, 0.2, 0.62)};
  for (double K : {4.1, 9.0, 50.0}) {
    const ModelResults r = eval(c, K);
    double k = 0, term_sum = 0;
    for (const auto& d : r.classes) {
      k += (d.model_class.volume_fraction / d.beta) / (1 / r.cpm - 1 / d.cpm_gamma);
      term_sum += d.cpm_compaction_term;
    }
    CHECK(k == doctest::Approx(K).epsilon(1e-10));
    CHECK(term_sum == doctest::Approx(K).epsilon(1e-10));
    CHECK(r.cpm < r.cpm_virtual);
    double gmin = 1;
    for (const auto& d : r.classes) gmin = std::min(gmin, d.cpm_gamma);
    CHECK(r.cpm_virtual == gmin);
    CHECK(r.classes[r.cpm_dominant].cpm_gamma == gmin);
  }
  // with β and γ fixed, more compaction packs denser, up to γ_min
  const ModelResults r = eval(c, 9.0);
  std::vector<double> y, b, g;
  for (const auto& d : r.classes) {
    y.push_back(d.model_class.volume_fraction);
    b.push_back(d.beta);
    g.push_back(d.cpm_gamma);
  }
  double previous = 0;
  for (double K : {0.1, 1.0, 4.1, 9.0, 100.0, 1e4, 1e8}) {
    const double phi = resos::models::cpm_packing_density(y, b, g, K);
    CHECK(phi > previous);
    CHECK(phi < r.cpm_virtual);
    previous = phi;
  }
  CHECK(previous == doctest::Approx(r.cpm_virtual).epsilon(1e-7));
  CHECK(resos::models::cpm_packing_density(y, b, g, 9.0) == doctest::Approx(r.cpm).epsilon(1e-14));
}

TEST_CASE("models: infinite size ratio limit, gamma at the optimum = beta1 + (1 - beta1) beta2") {
  const double b1 = 0.62, b2 = 0.66, ratio = 1e-10;
  const double g_opt = b1 + (1 - b1) * b2;
  const double y1 = b1 / g_opt;  // coarse share at which the fines exactly fill the coarse voids
  auto at = [&](double y_coarse) { return eval({cls(1.0, y_coarse, b1), cls(ratio, 1 - y_coarse, b2)}, inf); };
  const ModelResults r = at(y1);
  CHECK(r.cpm_virtual == doctest::Approx(g_opt).epsilon(1e-4));
  CHECK(r.cpm == doctest::Approx(g_opt).epsilon(1e-4));  // K = ∞: actual = virtual
  CHECK(r.lpdm == doctest::Approx(g_opt).epsilon(1e-4));
  CHECK(r.lmpm == doctest::Approx(g_opt).epsilon(1e-6));  // f(0) = g(0) = 1 exactly
  // and it is the maximum of the curve
  for (double dy : {-0.02, 0.02}) {
    CHECK(at(y1 + dy).cpm_virtual < r.cpm_virtual);
    CHECK(at(y1 + dy).lmpm < r.lmpm);
  }
  // the classic Toufar is not exact there (k_s(1) = 11/16), but k_d → 1
  CHECK(resos::models::toufar_ks(1.0) == doctest::Approx(11.0 / 16.0));
}

TEST_CASE("models: equal sizes give the monosize value") {
  const ModelResults r = eval({cls(2.0, 0.4, 0.63), cls(2.0, 0.6, 0.63)});
  CHECK(r.cpm == doctest::Approx(0.63).epsilon(1e-12));
  CHECK(r.lpdm == doctest::Approx(0.63).epsilon(1e-12));
  CHECK(r.lmpm == doctest::Approx(0.63).epsilon(1e-12));
  CHECK(r.toufar == doctest::Approx(0.63).epsilon(1e-12));
  CHECK(r.toufar_modified == doctest::Approx(0.63).epsilon(1e-12));
  // different eigen-densities at one size: the specific volumes average (harmonic mean)
  const double h = 1 / (0.4 / 0.60 + 0.6 / 0.66);
  const ModelResults m = eval({cls(2.0, 0.4, 0.60), cls(2.0, 0.6, 0.66)}, inf);
  CHECK(m.cpm_virtual == doctest::Approx(h).epsilon(1e-12));
  CHECK(m.lmpm == doctest::Approx(h).epsilon(1e-12));
  CHECK(m.toufar == doctest::Approx(h).epsilon(1e-12));
}

TEST_CASE("models: results do not depend on the order of the classes") {
  std::vector<ModelClass> c = {cls(0.444, 0.2056, 0.64476), cls(0.94, 0.0978, 0.65943), cls(1.552, 0.0874, 0.64879),
                               cls(2.963, 0.1509, 0.64315), cls(6.003, 0.2318, 0.62562), cls(10.022, 0.2266, 0.59147)};
  const ModelResults ref = eval(c);
  std::sort(c.begin(), c.end(), [](const ModelClass& a, const ModelClass& b) { return a.diameter < b.diameter; });
  int permutations = 0;
  do {
    if (++permutations % 37 != 1) continue;  // a spread of the 720 orders
    const ModelResults r = eval(c);
    CHECK(r.cpm == ref.cpm);
    CHECK(r.cpm_virtual == ref.cpm_virtual);
    CHECK(r.lpdm == ref.lpdm);
    CHECK(r.lmpm == ref.lmpm);
    CHECK(r.toufar == ref.toufar);
    CHECK(r.toufar_modified == ref.toufar_modified);
    CHECK(r.cpm_dominant == ref.cpm_dominant);
  } while (std::next_permutation(c.begin(), c.end(), [](const ModelClass& a, const ModelClass& b) { return a.diameter < b.diameter; }));
  CHECK(permutations == 720);
  // classes sorted coarse to fine in the result
  for (std::size_t i = 1; i < ref.classes.size(); ++i) CHECK(ref.classes[i - 1].model_class.diameter > ref.classes[i].model_class.diameter);
}

TEST_CASE("models: binary curve, ends at the eigen-densities and a maximum between") {
  const double phi_c = 0.62, phi_f = 0.645, ratio = 0.2;
  auto curve = [&](double y_coarse) {
    return eval({cls(1.0, y_coarse, phi_c), cls(ratio, 1 - y_coarse, phi_f)}, 9.0);
  };
  // ends: a class with zero volume is dropped, the mixture is the other class alone
  CHECK(curve(1.0).cpm == doctest::Approx(phi_c).epsilon(1e-12));
  CHECK(curve(0.0).cpm == doctest::Approx(phi_f).epsilon(1e-12));
  // near the ends the models approach the eigen-densities continuously
  for (double e : {1e-7}) {
    const ModelResults a = curve(1 - e), b = curve(e);
    for (double v : {a.cpm, a.lpdm, a.lmpm, a.toufar, a.toufar_modified}) CHECK(v == doctest::Approx(phi_c).epsilon(1e-5));
    for (double v : {b.cpm, b.lpdm, b.lmpm, b.toufar, b.toufar_modified}) CHECK(v == doctest::Approx(phi_f).epsilon(1e-5));
  }
  // one maximum strictly inside, above both ends: rises then falls
  std::vector<double> cpm, lmpm, lpdm, tm;
  for (int k = 1; k < 100; ++k) {
    const ModelResults r = curve(k / 100.0);
    cpm.push_back(r.cpm);
    lmpm.push_back(r.lmpm);
    lpdm.push_back(r.lpdm);
    tm.push_back(r.toufar_modified);
  }
  for (const auto* v : {&cpm, &lmpm, &lpdm, &tm}) {
    const auto top = std::max_element(v->begin(), v->end());
    CHECK(*top > phi_f + 0.02);
    CHECK(top != v->begin());
    CHECK(top != v->end() - 1);
    for (auto it = v->begin(); it + 1 != v->end(); ++it) {
      if (it + 1 <= top) CHECK(*(it + 1) >= *it - 1e-12);
      else CHECK(*(it + 1) <= *it + 1e-12);
    }
  }
  // the maximum sits on the coarse-rich side (~60–75 % coarse) for ratio 0.2
  const auto imax = std::max_element(cpm.begin(), cpm.end()) - cpm.begin() + 1;
  CHECK(imax > 55);
  CHECK(imax < 80);
}

TEST_CASE("models: interaction functions and Toufar pieces") {
  using namespace resos::models;
  CHECK(loosening_effect(1.0) == 1.0);
  CHECK(wall_effect(1.0) == 1.0);
  CHECK(loosening_effect(0.0) == 0.0);
  CHECK(wall_effect(0.0) == 0.0);
  CHECK(loosening_effect(0.5) == doctest::Approx(std::sqrt(1 - std::pow(0.5, 1.02))));
  CHECK(wall_effect(0.5) == doctest::Approx(1 - std::pow(0.5, 1.5)));
  CHECK(yu_standish_f(0.0) == 1.0);
  CHECK(yu_standish_g(0.0) == 1.0);
  CHECK(yu_standish_f(1.0) == 0.0);
  CHECK(yu_standish_g(1.0) == 0.0);
  CHECK(yu_standish_f(0.5) == doctest::Approx(std::pow(0.5, 3.3) + 1.4 * std::pow(0.5, 2.7)));
  CHECK(toufar_ks(0.0) == 0.0);
  CHECK(toufar_ks(1e9) == doctest::Approx(1.0));
  // modified k_s: the published line reaches the original curve at x = 0.4753 (to 6e-4)
  CHECK(toufar_ks_modified(0.4753 - 1e-12) == doctest::Approx(toufar_ks(0.4753)).epsilon(2e-3));
  CHECK(toufar_ks_modified(0.3) > toufar_ks(0.3));
  CHECK(toufar_ks_modified(0.8) == toufar_ks(0.8));
  // Toufar binary end points and k_d = 0 for equal sizes
  CHECK(toufar_binary(0.6, 0.65, 0.0, 1, 10, false) == 0.65);
  CHECK(toufar_binary(0.6, 0.65, 1.0, 1, 10, true) == 0.6);
  CHECK(toufar_binary(0.6, 0.65, 0.3, 5, 5, true) == doctest::Approx(1 / (0.3 / 0.6 + 0.7 / 0.65)));
}

TEST_CASE("models: bad input is refused with a message naming the class") {
  auto message = [](const std::vector<ModelClass>& c, double K = 9.0) -> std::string {
    try {
      eval(c, K);
    } catch (const std::invalid_argument& e) {
      return e.what();
    }
    return "";
  };
  CHECK(message({cls(1, 1, 1.2)}).find("eigen-density 1.2 is outside (0, 1)") != std::string::npos);
  CHECK(message({cls(1, 0.5, 0.6), cls(0.5, 0.5, 0.0)}).find("class d = 0.5") != std::string::npos);
  CHECK(message({cls(1, 0.5, 0.6), cls(0.5, 0.5, -0.1)}).find("outside (0, 1)") != std::string::npos);
  ModelClass missing = cls(0.3, 0.5, 0.6);
  missing.eigen_density.reset();
  CHECK(message({cls(1, 0.5, 0.6), missing}).find("no eigen-density") != std::string::npos);
  CHECK(message({cls(1, 0.5, 0.6), missing}).find("--eigen simulate") != std::string::npos);
  CHECK(message({}).find("at least one class") != std::string::npos);
  CHECK(message({cls(1, 0.0, 0.6)}).find("at least one class") != std::string::npos);
  CHECK(message({cls(1, -0.2, 0.6)}).find("volume fraction") != std::string::npos);
  CHECK(message({cls(-1, 1, 0.6)}).find("diameter") != std::string::npos);
  CHECK(message({cls(1, 1, 0.6)}, 0.0).find("compaction index") != std::string::npos);
  CHECK(message({cls(1, 1, 0.6)}, std::nan("")).find("compaction index") != std::string::npos);
  CHECK(message({cls(1, 1, 0.6)}, -3).find("compaction index") != std::string::npos);
}

TEST_CASE("models: model classes from size classes") {
  std::vector<resos::SizeClass> s(4);
  s[0] = {1.0, 0.0, 0.3, 0, 0.60};   // discrete 1.0 of component 0
  s[1] = {1.0, 0.0, 0.2, 1, 0.66};   // discrete 1.0 of component 1: merged
  s[2] = {2.0, 1.0, 0.4, 1, 0.62};   // sieve class (1, 2]: d = sqrt(2)
  s[3] = {0.5, 0.0, 0.1, 0, std::nullopt};
  const auto m = resos::models::model_classes(s);
  REQUIRE(m.size() == 3);
  CHECK(m[0].diameter == doctest::Approx(std::sqrt(2.0)));
  CHECK(m[0].lower == 1.0);
  CHECK(m[0].upper == 2.0);
  CHECK(m[1].diameter == 1.0);
  CHECK(m[1].volume_fraction == doctest::Approx(0.5));
  CHECK(*m[1].eigen_density == doctest::Approx(0.5 / (0.3 / 0.60 + 0.2 / 0.66)));
  CHECK(m[1].components == std::vector<int>{0, 1});
  CHECK(!m[2].eigen_density);
  // merging equal sizes does not change the linear models or the CPM
  std::vector<ModelClass> split = {cls(1.0, 0.3, 0.60), cls(1.0, 0.2, 0.66), cls(std::sqrt(2.0), 0.4, 0.62), cls(0.5, 0.1, 0.64)};
  auto merged = m;
  merged[2].eigen_density = 0.64;
  for (double K : {9.0, inf}) {
    const ModelResults a = eval(split, K), b = eval(merged, K);
    CHECK(a.cpm == doctest::Approx(b.cpm).epsilon(1e-12));
    CHECK(a.cpm_virtual == doctest::Approx(b.cpm_virtual).epsilon(1e-12));
    CHECK(a.lpdm == doctest::Approx(b.lpdm).epsilon(1e-12));
    CHECK(a.lmpm == doctest::Approx(b.lmpm).epsilon(1e-12));
  }
}

TEST_CASE("models: the glass-bead mixtures, ordering of the models") {
  // Fuller3 of data/validation/glass_beads_composition.csv with its measured eigen-densities.
  const std::vector<ModelClass> c = {cls(0.444, 20.56, 0.64476), cls(0.940, 9.78, 0.65943), cls(1.552, 8.74, 0.64879),
                                     cls(2.963, 15.09, 0.64315), cls(6.003, 23.18, 0.62562), cls(10.022, 22.66, 0.59147)};
  const ModelResults r41 = eval(c, 4.1), r9 = eval(c, 9.0), rinf = eval(c, inf);
  CHECK(r41.cpm < r9.cpm);
  CHECK(r9.cpm < rinf.cpm);
  CHECK(r9.cpm < r9.cpm_virtual);
  // every model says the mixture packs denser than its densest class alone, and below 1
  for (const ModelResults* r : {&r41, &r9, &rinf})
    for (double v : {r->cpm, r->lpdm, r->lmpm, r->toufar, r->toufar_modified}) {
      CHECK(v > 0.66);
      CHECK(v < 0.95);
    }
  const std::string table = resos::models::format_models_table(r9, "mm", {{"measured", 0.7899, std::nullopt}});
  CHECK(table.find("CPM, K = 9") != std::string::npos);
  CHECK(table.find("modified Toufar") != std::string::npos);
  CHECK(table.find("measured") != std::string::npos);
  CHECK(table.find("0.7899") != std::string::npos);
}

TEST_CASE("models: Toufar from coarse to fine keeps the identities") {
  ModelOptions o;
  o.toufar_order = ModelOptions::ToufarOrder::coarse_to_fine;
  const ModelResults same = evaluate_models({cls(2.0, 0.4, 0.63), cls(2.0, 0.6, 0.63)}, o);
  CHECK(same.toufar == doctest::Approx(0.63).epsilon(1e-12));
  CHECK(same.toufar_order == "coarse_to_fine");
  const ModelResults mono = evaluate_models({cls(2.0, 1.0, 0.61)}, o);
  CHECK(mono.toufar_modified == 0.61);
  // binary: both orders are the same single combination
  const std::vector<ModelClass> bin = {cls(1.0, 0.7, 0.62), cls(0.1, 0.3, 0.64)};
  CHECK(evaluate_models(bin, o).toufar == doctest::Approx(eval(bin).toufar).epsilon(1e-14));
  CHECK(eval(bin).toufar == doctest::Approx(resos::models::toufar_binary(0.64, 0.62, 0.3, 0.1, 1.0, false)).epsilon(1e-14));
  // few fines (x < 0.4753): the modified form counts them as filling voids, denser than the original
  const std::vector<ModelClass> few = {cls(1.0, 0.95, 0.62), cls(0.1, 0.05, 0.64)};
  CHECK(eval(few).toufar_modified > eval(few).toufar + 0.005);
}

TEST_CASE("models: size-range sample for simulated eigen-densities") {
  const auto d = resos::models::size_range_sample(0.5, 1000);
  REQUIRE(d.size() == 1000);
  CHECK(d.front() > 0.5);
  CHECK(d.back() < 1.0);
  CHECK(std::is_sorted(d.begin(), d.end()));
  // volume uniform in ln d: the lower half of [ln 0.5, 0] holds half the volume
  double lower = 0, total = 0;
  for (double x : d) {
    total += x * x * x;
    if (x < std::sqrt(0.5)) lower += x * x * x;
  }
  CHECK(lower / total == doctest::Approx(0.5).epsilon(0.01));
  CHECK_THROWS(resos::models::size_range_sample(1.0, 10));
  CHECK_THROWS(resos::models::size_range_sample(0.5, 1));
}

TEST_CASE("models: simulated eigen-densities, one packing per class shape, cached on disk") {
  namespace fs = std::filesystem;
  const resos_test::TempDir scratch("models_cache");  // unique: suites may run side by side
  const fs::path cache = scratch.path / "cache";
  resos::models::EigenSimulationOptions so;
  so.n = 200;
  so.seed = 3;
  so.density_tolerance = 1e-3;  // small and coarse: the test is about counting and caching
  so.cache_dir = cache;
  std::vector<ModelClass> c = {cls(10.0, 0.3, 0.5), cls(1.0, 0.3, 0.5), cls(0.1, 0.2, 0.5), cls(0.3, 0.2, 0.5)};
  c[3].lower = 0.15;  // a size range (0.15, 0.3]
  c[3].upper = 0.3;
  c[3].diameter = std::sqrt(0.15 * 0.3);
  resos::models::EigenDensitySimulator sim(so);
  resos::models::simulate_eigen_densities(c, sim, true);
  CHECK(sim.packings() == 2);  // one monodisperse packing serves the three discrete sizes
  CHECK(*c[0].eigen_density == *c[1].eigen_density);
  CHECK(*c[1].eigen_density == *c[2].eigen_density);
  for (const auto& k : c) {
    CHECK(k.eigen_source == resos::models::EigenSource::simulated);
    CHECK(*k.eigen_density > 0.55);
    CHECK(*k.eigen_density < 0.70);
  }
  CHECK(std::distance(fs::directory_iterator(cache), fs::directory_iterator()) == 2);
  // a second run reads the cache and packs nothing
  std::vector<ModelClass> again = c;
  for (auto& k : again) k.eigen_density.reset();
  resos::models::EigenDensitySimulator sim2(so);
  resos::models::simulate_eigen_densities(again, sim2, false);
  CHECK(sim2.packings() == 0);
  for (std::size_t i = 0; i < c.size(); ++i) CHECK(*again[i].eigen_density == *c[i].eigen_density);
  // only the missing ones are filled when replace_all is false
  std::vector<ModelClass> partial = {cls(1.0, 0.5, 0.61), cls(0.5, 0.5, 0.61)};
  partial[1].eigen_density.reset();
  resos::models::simulate_eigen_densities(partial, sim2, false);
  CHECK(*partial[0].eigen_density == 0.61);
  CHECK(*partial[1].eigen_density == *c[0].eigen_density);
}

#ifdef RESOS_SOURCE_DIR
TEST_CASE("models: the glass-bead examples give the models of the validation CSVs") {
  // examples/*.toml carry the compositions and eigen-densities of data/validation/.
  struct Case {
    const char* file;
    std::vector<ModelClass> classes;
  };
  const std::vector<Case> cases = {
      {"fuller1.toml", {cls(0.444, 37.95, 0.64476), cls(0.940, 18.06, 0.65943), cls(1.552, 16.13, 0.64879), cls(2.963, 27.86, 0.64315)}},
      {"fuller2.toml",
       {cls(0.444, 26.59, 0.64476), cls(0.940, 12.65, 0.65943), cls(1.552, 11.30, 0.64879), cls(2.963, 19.52, 0.64315),
        cls(6.003, 29.94, 0.62562)}},
      {"fuller3.toml",
       {cls(0.444, 20.56, 0.64476), cls(0.940, 9.78, 0.65943), cls(1.552, 8.74, 0.64879), cls(2.963, 15.09, 0.64315),
        cls(6.003, 23.18, 0.62562), cls(10.022, 22.66, 0.59147)}},
      {"bidisperse1.toml", {cls(0.444, 34.41, 0.64476), cls(1.552, 65.59, 0.64879)}},
      {"bidisperse2.toml", {cls(0.940, 40.36, 0.65943), cls(6.003, 59.64, 0.62562)}},
      {"tridisperse.toml", {cls(0.444, 34.05, 0.64476), cls(0.940, 50.94, 0.65943), cls(2.963, 15.01, 0.64315)}},
  };
  for (const Case& c : cases) {
    INFO(c.file);
    const resos::Mixture m = resos::io::read_mixture_file(std::filesystem::path(RESOS_SOURCE_DIR) / "examples" / c.file);
    const auto classes = resos::models::model_classes(resos::size_classes(m));
    REQUIRE(classes.size() == c.classes.size());
    for (double K : {4.1, 9.0, inf}) {
      const ModelResults a = eval(classes, K), b = eval(c.classes, K);
      CHECK(a.cpm == doctest::Approx(b.cpm).epsilon(1e-9));
      CHECK(a.cpm_virtual == doctest::Approx(b.cpm_virtual).epsilon(1e-9));
      CHECK(a.lpdm == doctest::Approx(b.lpdm).epsilon(1e-9));
      CHECK(a.lmpm == doctest::Approx(b.lmpm).epsilon(1e-9));
      CHECK(a.toufar == doctest::Approx(b.toufar).epsilon(1e-9));
      CHECK(a.toufar_modified == doctest::Approx(b.toufar_modified).epsilon(1e-9));
      CHECK(a.cpm_dominant == b.cpm_dominant);
    }
  }
  // Fuller3 at K = 9, the figure of docs/models.md
  const resos::Mixture f3 = resos::io::read_mixture_file(std::filesystem::path(RESOS_SOURCE_DIR) / "examples/fuller3.toml");
  CHECK(eval(resos::models::model_classes(resos::size_classes(f3)), 9.0).cpm == doctest::Approx(0.8111).epsilon(1e-4));
}
#endif

#ifdef RESOS_BINARY
TEST_CASE("models: resos models command, JSON and errors") {
  namespace fs = std::filesystem;
  const resos_test::TempDir scratch("models_cli");
  const fs::path& dir = scratch.path;
  const fs::path mix = dir / "bidisperse.toml";
  {
    std::ofstream out(mix);
    out << "name = \"Bidisperse1\"\nunit = \"mm\"\nshare_basis = \"mass\"\n\n"
           "[[component]]\nname = \"beads 0.444\"\ndensity = 2.5\nshare = 34.41\n"
           "psd = { type = \"discrete\", diameters = [0.444], shares = [100], eigen_densities = [0.64476] }\n\n"
           "[[component]]\nname = \"beads 1.552\"\ndensity = 2.5\nshare = 65.59\neigen_density = 0.64879\n"
           "psd = { type = \"discrete\", diameters = [1.552], shares = [100] }\n";
  }
  const fs::path json = dir / "models.json";
  int status = 0;
  const std::string out = run_command(std::string(RESOS_BINARY) + " models " + mix.string() + " --K 4.1 --json " + json.string(), status);
  INFO(out);
  REQUIRE(status == 0);
  CHECK(out.find("CPM, K = 4.1") != std::string::npos);
  REQUIRE(fs::exists(json));
  nlohmann::json j;
  std::ifstream(json) >> j;
  for (const char* key : {"cpm", "cpm_virtual", "lpdm", "lmpm", "toufar", "toufar_modified"}) {
    REQUIRE(j.contains(key));
    CHECK(j[key].is_number());
  }
  CHECK(j["K"].get<double>() == 4.1);
  CHECK(j["eigen_source"] == "file");
  REQUIRE(j["classes"].size() == 2);
  CHECK(j["classes"][0]["diameter"].get<double>() == 1.552);
  CHECK(j["classes"][0]["volume_fraction"].get<double>() == doctest::Approx(0.6559));
  CHECK(j["dominant_class"].is_number_integer());
  // the library gives the same numbers as the file
  const ModelResults r = eval({cls(0.444, 0.3441, 0.64476), cls(1.552, 0.6559, 0.64879)}, 4.1);
  CHECK(j["cpm"].get<double>() == doctest::Approx(r.cpm).epsilon(1e-12));
  CHECK(j["toufar_modified"].get<double>() == doctest::Approx(r.toufar_modified).epsilon(1e-12));

  // K = inf: virtual packing density, written as the string "inf"
  const fs::path json_inf = dir / "inf.json";
  run_command(std::string(RESOS_BINARY) + " models " + mix.string() + " --K inf --json " + json_inf.string(), status);
  REQUIRE(status == 0);
  nlohmann::json ji;
  std::ifstream(json_inf) >> ji;
  CHECK(ji["K"] == "inf");
  CHECK(ji["cpm"].get<double>() == ji["cpm_virtual"].get<double>());

  // a class without eigen-density: one-line error, exit 1, no JSON
  const fs::path bad = dir / "missing.toml";
  {
    std::ofstream o(bad);
    o << "name = \"x\"\nunit = \"mm\"\n[[component]]\nname = \"sand\"\ndensity = 2.6\nshare = 100\n"
         "psd = { type = \"rrsb\", d_prime = 0.3, n = 2.0, d_min = 0.1, d_max = 1.0 }\n";
  }
  const fs::path bad_json = dir / "bad.json";
  const std::string err = run_command(std::string(RESOS_BINARY) + " models " + bad.string() + " --json " + bad_json.string(), status);
  CHECK(status != 0);
  CHECK(err.find("eigen_density") != std::string::npos);
  CHECK(err.find("--eigen simulate") != std::string::npos);
  CHECK(std::count(err.begin(), err.end(), '\n') == 1);
  CHECK(!fs::exists(bad_json));
  // bad K
  run_command(std::string(RESOS_BINARY) + " models " + mix.string() + " --K -2", status);
  CHECK(status != 0);
}
#endif
