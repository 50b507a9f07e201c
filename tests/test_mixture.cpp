// Mixture files and their discretisation (docs/mixture-format.md): conversions mass → volume → number,
// each PSD law, CSV import, every class of bad input, and the shipped examples.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <numeric>
#include <sstream>
#include <string>
#include <vector>

#include <unistd.h>

#include "io/mixture_file.hpp"
#include "resos/mixture.hpp"

namespace fs = std::filesystem;
using namespace resos;
using resos::io::InputError;

namespace {

// One folder per process (CTest runs test cases in parallel processes), removed at exit.
struct TempDir {
  fs::path path = fs::temp_directory_path() / ("resos_test_mixture_" + std::to_string(::getpid()));
  TempDir() { fs::create_directories(path); }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
};

fs::path temp_dir() {
  static const TempDir dir;
  return dir.path;
}

fs::path write_file(const std::string& name, const std::string& text) {
  const fs::path p = temp_dir() / name;
  std::ofstream(p, std::ios::binary) << text;
  return p;
}

Mixture parse_text(const std::string& text, const std::string& name = "ok.toml") {
  return io::read_mixture_file(write_file(name, text));
}

double total_volume(const std::vector<SizeClass>& classes) {
  double s = 0;
  for (const auto& k : classes) s += k.volume_fraction;
  return s;
}

// Writes `text` to a temporary file, reads it and checks the one-line error
// "FILE:LINE: KEY: ..." names that file, line and key and mentions `fragment`.
void expect_error(const std::string& text, int line, const std::string& key, const std::string& fragment) {
  static int counter = 0;
  const fs::path p = write_file("bad_" + std::to_string(++counter) + ".toml", text);
  CAPTURE(text);
  try {
    (void)io::read_mixture_file(p);
    FAIL("no error for bad input");
  } catch (const InputError& e) {
    const std::string what = e.what();
    CAPTURE(what);
    const std::string head = p.string() + ":" + std::to_string(line) + ": " + key + ": ";
    CHECK(what.rfind(head, 0) == 0);
    CHECK(what.find(fragment) != std::string::npos);
    CHECK(what.find('\n') == std::string::npos);
    CHECK(e.file() == p.string());
    CHECK(e.line() == line);
    CHECK(e.key() == key);
  }
}

Component discrete_component(std::string name, double density, double share, std::vector<double> d, std::vector<double> s) {
  Component c;
  c.name = std::move(name);
  c.density = density;
  c.share = share;
  c.psd.law = PsdLaw::discrete;
  c.psd.diameters = std::move(d);
  c.psd.shares = std::move(s);
  return c;
}

}  // namespace

TEST_CASE("mixture: mass shares -> volume fractions -> number distribution with two densities") {
  // 40 % by mass of density 2 at d = 1, 60 % of density 4 at d = 2.
  // w/ρ: 20 and 15 → v = 4/7, 3/7; number weights v/d³: 4/7 and 3/56 → p = 32/35, 3/35.
  Mixture m;
  m.components = {discrete_component("light", 2.0, 40, {1.0}, {100}), discrete_component("heavy", 4.0, 60, {2.0}, {100})};
  const auto v = component_volume_shares(m);
  REQUIRE(v.size() == 2);
  CHECK(v[0] == doctest::Approx(4.0 / 7.0));
  CHECK(v[1] == doctest::Approx(3.0 / 7.0));
  const auto classes = size_classes(m);
  REQUIRE(classes.size() == 2);
  CHECK(classes[0].volume_fraction == doctest::Approx(4.0 / 7.0));
  CHECK(classes[1].volume_fraction == doctest::Approx(3.0 / 7.0));
  CHECK(classes[0].component == 0);
  CHECK(classes[1].component == 1);
  const auto nd = number_distribution(classes);
  REQUIRE(nd.size() == 2);
  CHECK(nd.diameter[0] == 1.0);
  CHECK(nd.probability[0] == doctest::Approx(32.0 / 35.0));
  CHECK(nd.probability[1] == doctest::Approx(3.0 / 35.0));

  // By volume the densities do not matter: v = 0.4, 0.6 → p ∝ 0.4, 0.075.
  m.share_basis = ShareBasis::volume;
  const auto nv = number_distribution(m);
  CHECK(nv.probability[0] == doctest::Approx(0.4 / 0.475));

  // The same through a file.
  const Mixture f = parse_text(R"(unit = "mm"
share_basis = "mass"
[[component]]
name = "light"
density = 2
share = 40
psd = { type = "discrete", diameters = [1], shares = [100] }
[[component]]
name = "heavy"
density = 4
share = 60
psd = { type = "discrete", diameters = [2], shares = [100] }
)");
  CHECK(f.components.size() == 2);
  CHECK(f.components[1].line == 8);
  CHECK(number_distribution(f).probability[0] == doctest::Approx(32.0 / 35.0));
}

TEST_CASE("mixture: number-basis shares are converted with s^3 and recovered exactly") {
  Mixture m;
  Component c = discrete_component("beads", 2.5, 100, {1.0, 2.0}, {50, 50});
  c.psd.basis = ShareBasis::number;
  m.components = {c};
  const auto classes = size_classes(m);
  REQUIRE(classes.size() == 2);
  CHECK(classes[0].volume_fraction == doctest::Approx(1.0 / 9.0));  // 1³ : 2³
  CHECK(classes[1].volume_fraction == doctest::Approx(8.0 / 9.0));
  const auto nd = number_distribution(classes);
  CHECK(nd.probability[0] == doctest::Approx(0.5));
  CHECK(nd.probability[1] == doctest::Approx(0.5));
}

TEST_CASE("mixture: equal diameters of different components merge in the number distribution") {
  Mixture m;
  m.share_basis = ShareBasis::volume;
  m.components = {discrete_component("a", 2.5, 30, {1.0, 2.0}, {50, 50}), discrete_component("b", 2.5, 70, {2.0}, {100})};
  const auto classes = size_classes(m);
  CHECK(classes.size() == 3);  // classes stay per component
  const auto nd = number_distribution(classes);
  REQUIRE(nd.size() == 2);
  CHECK(nd.diameter[1] == 2.0);
  // volume at d = 2: 0.15 + 0.7 = 0.85, at d = 1: 0.15 → number ∝ 0.15 and 0.85/8
  CHECK(nd.probability[0] == doctest::Approx(0.15 / (0.15 + 0.85 / 8)));
}

TEST_CASE("mixture: discrete eigen densities per diameter or else the component's") {
  Mixture m;
  m.share_basis = ShareBasis::volume;
  Component a = discrete_component("a", 2.5, 50, {1.0, 3.0}, {40, 60});
  a.psd.eigen_densities = {0.64, 0.62};
  a.eigen_density = 0.5;  // overridden per diameter
  Component b = discrete_component("b", 2.5, 50, {2.0}, {100});
  b.eigen_density = 0.6;
  Component c = discrete_component("c", 2.5, 0, {5.0}, {100});  // share 0: no classes
  m.components = {a, b, c};
  const auto k = size_classes(m);
  REQUIRE(k.size() == 3);
  CHECK(k[0].eigen_density.value() == 0.64);
  CHECK(k[1].eigen_density.value() == 0.62);
  CHECK(k[2].eigen_density.value() == 0.6);
  CHECK(k[0].lower == 0.0);
  CHECK(k[1].volume_fraction == doctest::Approx(0.3));
}

TEST_CASE("mixture: RRSB discretisation on the geometric grid") {
  Component c;
  c.psd.law = PsdLaw::rrsb;
  c.psd.d_prime = 25;
  c.psd.n = 1.1;
  c.psd.d_min = 1;
  c.psd.d_max = 125;
  c.share = 100;
  const auto k = component_size_classes(c, 20);
  // K = ⌈20·log10(125)⌉ = ⌈41.94⌉ = 42 classes with ratio 125^(1/42)
  REQUIRE(k.size() == 42);
  CHECK(total_volume(k) == doctest::Approx(1.0).epsilon(1e-12));
  CHECK(k.front().lower == 1.0);
  CHECK(k.back().diameter == 125.0);
  const double r = std::pow(125.0, 1.0 / 42.0);
  CHECK(k.front().diameter == doctest::Approx(r));
  for (std::size_t i = 1; i < k.size(); ++i) CHECK(k[i].lower == doctest::Approx(k[i - 1].diameter));
  auto F = [](double d) { return 1.0 - std::exp(-std::pow(d / 25.0, 1.1)); };
  const double norm = F(125) - F(1);
  CHECK(k[0].volume_fraction == doctest::Approx((F(r) - F(1)) / norm));
  CHECK(k[20].volume_fraction == doctest::Approx((F(std::pow(r, 21)) - F(std::pow(r, 20))) / norm));
  // the psd's own classes_per_decade wins over the mixture's
  c.psd.classes_per_decade = 5;
  CHECK(component_size_classes(c, 20).size() == 11);  // ⌈5·2.097⌉
}

TEST_CASE("mixture: lognormal discretisation symmetric about the median") {
  Component c;
  c.psd.law = PsdLaw::lognormal;
  c.psd.median = 10;
  c.psd.sigma = 0.5;
  c.psd.d_min = 10 * std::exp(-2.0);
  c.psd.d_max = 10 * std::exp(2.0);  // ±4σ, 4/ln 10 = 1.737 decades
  const auto k = component_size_classes(c, 10);
  REQUIRE(k.size() == 18);  // ⌈17.37⌉
  CHECK(total_volume(k) == doctest::Approx(1.0));
  for (std::size_t i = 0; i < k.size(); ++i) CHECK(k[i].volume_fraction == doctest::Approx(k[k.size() - 1 - i].volume_fraction));
  // the middle two classes hold the most
  const auto largest = std::max_element(k.begin(), k.end(), [](const SizeClass& a, const SizeClass& b) {
    return a.volume_fraction < b.volume_fraction;
  });
  CHECK(largest->volume_fraction == doctest::Approx(k[8].volume_fraction));
  // share of the class just below the median: (Φ(0) − Φ(z_8)) / (Φ(4) − Φ(−4))
  const double z = std::log(k[8].diameter / 10) / 0.5;  // upper end of class 9 is the median
  CHECK(z == doctest::Approx(0.0).epsilon(1e-9));
  auto Phi = [](double x) { return 0.5 * std::erfc(-x / std::sqrt(2.0)); };
  const double norm = Phi(4) - Phi(-4);
  CHECK(k[8].volume_fraction == doctest::Approx((Phi(0) - Phi(std::log(k[7].diameter / 10) / 0.5)) / norm));
}

TEST_CASE("mixture: Andreasen and Funk-Dinger") {
  Component fd;
  fd.psd.law = PsdLaw::funk_dinger;
  fd.psd.q = 0.25;
  fd.psd.d_min = 0.1;
  fd.psd.d_max = 4;
  const auto k = component_size_classes(fd, 20);
  REQUIRE(k.size() == 33);  // ⌈20·log10(40)⌉ = ⌈32.04⌉
  CHECK(total_volume(k) == doctest::Approx(1.0));
  const double s1 = 0.1 * std::pow(40.0, 1.0 / 33.0);
  CHECK(k[0].volume_fraction == doctest::Approx((std::pow(s1, 0.25) - std::pow(0.1, 0.25)) / (std::pow(4, 0.25) - std::pow(0.1, 0.25))));
  // Andreasen truncated at d_min is the Funk–Dinger curve
  Component an = fd;
  an.psd.law = PsdLaw::andreasen;
  const auto a = component_size_classes(an, 20);
  REQUIRE(a.size() == k.size());
  for (std::size_t i = 0; i < a.size(); ++i) CHECK(a[i].volume_fraction == doctest::Approx(k[i].volume_fraction));
  // Untruncated Fuller curve (q = 0.5): grid from where F = 1 % (4e-4, four decades below
  // d_max = 4) with the finer 1 % as one class at 4e-4
  Component fu;
  fu.psd.law = PsdLaw::andreasen;
  fu.psd.q = 0.5;
  fu.psd.d_max = 4;
  const auto f = component_size_classes(fu, 10);
  REQUIRE(f.size() == 41);
  CHECK(f[0].diameter == doctest::Approx(4e-4));
  CHECK(f[0].volume_fraction == doctest::Approx(0.01));
  CHECK(f[0].lower < f[0].diameter);
  CHECK(total_volume(f) == doctest::Approx(1.0));
  CHECK(f[1].volume_fraction == doctest::Approx(std::sqrt(4e-4 * std::pow(10.0, 0.1) / 4) - 0.01));
}

TEST_CASE("mixture: sieve curve classes") {
  const Mixture m = parse_text(R"(unit = "um"
[[component]]
name = "cement"
density = 3.1
psd = { type = "sieve", sizes = [1, 2, 4, 8, 16, 32, 63, 125], passing = [4, 10, 22, 40, 62, 84, 84, 100] }
)");
  const auto k = size_classes(m);
  // 8 sizes, the empty interval (32, 63] has no class
  REQUIRE(k.size() == 7);
  CHECK(k[0].diameter == 1.0);
  CHECK(k[0].lower == 0.5);  // one step (ratio 2) below the first sieve
  CHECK(k[0].volume_fraction == doctest::Approx(0.04));
  CHECK(k[1].volume_fraction == doctest::Approx(0.06));
  CHECK(k[1].lower == 1.0);
  CHECK(k[6].diameter == 125.0);
  CHECK(k[6].lower == 63.0);
  CHECK(k[6].volume_fraction == doctest::Approx(0.16));
  CHECK(total_volume(k) == doctest::Approx(1.0));
  // a curve ending at 99.8 is rescaled to 100; d_min sets the finest class's lower end
  const Mixture r = parse_text(R"([[component]]
density = 3.1
psd = { type = "sieve", sizes = [1, 2], passing = [49.9, 99.8], d_min = 0.2 }
)");
  const auto kr = size_classes(r);
  CHECK(kr[0].volume_fraction == doctest::Approx(0.5));
  CHECK(kr[0].lower == 0.2);
}

TEST_CASE("mixture: CSV laser-granulometry import") {
  const fs::path dir = temp_dir() / "csv";
  fs::create_directories(dir);
  // semicolons with decimal commas, coarsest size first, header and comments
  std::ofstream(dir / "laser.csv") << "# exported by the instrument\n"
                                      "Size [um];Q3 [%]\n"
                                      "\n"
                                      "10,0;100,0\n"
                                      "5;60,5  # comment\n"
                                      "2,5;20\n"
                                      "1;5\n";
  std::ofstream(dir / "mix.toml") << "unit = \"um\"\n[[component]]\nname = \"c\"\ndensity = 3.1\n"
                                     "psd = { type = \"csv\", file = \"laser.csv\", basis = \"volume\" }\n";
  const Mixture m = io::read_mixture_file(dir / "mix.toml");
  const PsdSpec& psd = m.components[0].psd;
  CHECK(psd.law == PsdLaw::sieve);
  CHECK(psd.basis == ShareBasis::volume);
  CHECK(psd.sizes == std::vector<double>{1, 2.5, 5, 10});
  CHECK(psd.passing == std::vector<double>{5, 20, 60.5, 100});
  CHECK(fs::path(psd.csv_file) == dir / "laser.csv");
  const auto k = size_classes(m);
  REQUIRE(k.size() == 4);
  CHECK(k[2].volume_fraction == doctest::Approx(0.405));

  // whitespace- and tab-separated, no header
  std::ofstream(dir / "plain.csv") << "1\t10\n2   55\n4 100\n";
  const PsdSpec p = io::read_psd_csv(dir / "plain.csv");
  CHECK(p.sizes == std::vector<double>{1, 2, 4});
  CHECK(p.passing == std::vector<double>{10, 55, 100});

  auto csv_error = [&](const std::string& text, int line, const std::string& key, const std::string& fragment) {
    const fs::path f = dir / "bad.csv";
    std::ofstream(f) << text;
    CAPTURE(text);
    try {
      (void)io::read_psd_csv(f);
      FAIL("no error");
    } catch (const InputError& e) {
      const std::string what = e.what();
      CAPTURE(what);
      CHECK(what.rfind(f.string() + ":" + std::to_string(line) + ": " + key + ": ", 0) == 0);
      CHECK(what.find(fragment) != std::string::npos);
    }
  };
  csv_error("size,passing\n1,10\n2,abc\n4,100\n", 3, "passing", "not a number");
  csv_error("1,10\n2,5\n4,100\n", 2, "passing", "must not decrease");
  csv_error("1,10,3\n", 1, "columns", "expected 2 columns");
  csv_error("1,10\n3,50\n2,100\n", 3, "size", "sizes must increase");
  csv_error("1,10\n2,50\n4,90\n", 3, "passing", "end at 100");
  csv_error("# nothing\n", 1, "size", "no rows");
  csv_error("1,10\n-2,50\n", 2, "size", "positive");

  // a missing table is reported at the psd's file key of the TOML file
  std::ofstream(dir / "missing.toml") << "[[component]]\ndensity = 3.1\npsd = { type = \"csv\", file = \"nope.csv\" }\n";
  try {
    (void)io::read_mixture_file(dir / "missing.toml");
    FAIL("no error");
  } catch (const InputError& e) {
    CHECK(std::string(e.what()).rfind((dir / "missing.toml").string() + ":3: component[1].psd.file: ", 0) == 0);
  }
}

TEST_CASE("mixture: bad input names file and line and key") {
  const std::string rrsb = "psd = { type = \"rrsb\", d_prime = 25, n = 1.1, d_min = 1, d_max = 125 }\n";
  // unknown keys, at every level
  expect_error("name = \"x\"\ncolour = 3\n[[component]]\n" + rrsb, 2, "colour", "unknown key");
  expect_error("[[component]]\ndensty = 2.5\n" + rrsb, 2, "component[1].densty", "did you mean \"density\"");
  expect_error("[[component]]\npsd = { type = \"rrsb\", d_prime = 25, n = 1.1, q = 2, d_min = 1, d_max = 125 }\n", 2,
               "component[1].psd.q", "unknown key for a rrsb PSD");
  // unknown law, unit, basis
  expect_error("[[component]]\npsd = { type = \"weibull\", d_max = 1 }\n", 2, "component[1].psd.type", "unknown PSD law \"weibull\"");
  expect_error("unit = \"inch\"\n[[component]]\n" + rrsb, 1, "unit", "unknown unit");
  expect_error("share_basis = \"weight\"\n[[component]]\n" + rrsb, 1, "share_basis", "unknown basis");
  expect_error("[[component]]\npsd = { type = \"discrete\", basis = \"count\", diameters = [1], shares = [100] }\n", 2,
               "component[1].psd.basis", "unknown basis \"count\"");
  // wrong types
  expect_error("[[component]]\ndensity = \"2.5\"\n" + rrsb, 2, "component[1].density", "expected a number, got a string");
  expect_error("name = 3\n[[component]]\n" + rrsb, 1, "name", "expected a string");
  expect_error("[[component]]\npsd = { type = \"discrete\", diameters = 1.0, shares = [100] }\n", 2, "component[1].psd.diameters",
               "expected an array");
  expect_error("[[component]]\npsd = \"rrsb\"\n", 2, "component[1].psd", "expected a table");
  expect_error("component = 5\n", 1, "component", "expected [[component]] tables");
  expect_error("classes_per_decade = 2.5\n[[component]]\n" + rrsb, 1, "classes_per_decade", "whole number");
  expect_error("classes_per_decade = 0\n[[component]]\n" + rrsb, 1, "classes_per_decade", "must lie in");
  // missing keys per law (reported at the psd's line)
  expect_error("[[component]]\n\npsd = { type = \"rrsb\", d_prime = 25, d_min = 1, d_max = 125 }\n", 3, "component[1].psd.n", "missing");
  expect_error("[[component]]\npsd = { type = \"lognormal\", median = 20, d_min = 1, d_max = 200 }\n", 2, "component[1].psd.sigma", "missing");
  expect_error("[[component]]\npsd = { type = \"funk_dinger\", q = 0.25, d_max = 4 }\n", 2, "component[1].psd.d_min", "missing");
  expect_error("[[component]]\npsd = { type = \"andreasen\", d_max = 4 }\n", 2, "component[1].psd.q", "missing");
  expect_error("[[component]]\npsd = { type = \"discrete\", diameters = [1] }\n", 2, "component[1].psd.shares", "missing");
  expect_error("[[component]]\npsd = { type = \"sieve\", sizes = [1, 2] }\n", 2, "component[1].psd.passing", "missing");
  expect_error("[[component]]\npsd = { type = \"csv\" }\n", 2, "component[1].psd.file", "missing");
  expect_error("[[component]]\npsd = { d_max = 4 }\n", 2, "component[1].psd.type", "missing");
  expect_error("[[component]]\nname = \"a\"\n", 1, "component[1].psd", "missing");
  expect_error("[[component]]\ndensity = 2\n" + rrsb + "[[component]]\ndensity = 2\nshare = 50\n" + rrsb, 1, "component[1].share", "missing");
  // shares not summing to 100
  expect_error("[[component]]\ndensity = 2\nshare = 40\n" + rrsb + "[[component]]\ndensity = 3\nshare = 50\n" + rrsb, 7,
               "component[2].share", "sum to 90 %");
  expect_error("[[component]]\npsd = { type = \"discrete\", diameters = [1, 2], shares = [50, 40] }\n", 2, "component[1].psd.shares",
               "sum to 90 %");
  expect_error("[[component]]\npsd = { type = \"discrete\", diameters = [1, 2], shares = [100] }\n", 2, "component[1].psd.shares",
               "1 shares for 2 diameters");
  // negative and non-finite values
  expect_error("[[component]]\ndensity = -1\n" + rrsb, 2, "component[1].density", "must be positive");
  expect_error("[[component]]\ndensity = 0\n" + rrsb, 2, "component[1].density", "must be positive");
  expect_error("[[component]]\nshare = -5\n" + rrsb, 2, "component[1].share", "must not be negative");
  expect_error("[[component]]\npsd = { type = \"rrsb\", d_prime = -25, n = 1.1, d_min = 1, d_max = 125 }\n", 2,
               "component[1].psd.d_prime", "must be positive");
  expect_error("[[component]]\npsd = { type = \"rrsb\", d_prime = 25, n = 1.1, d_min = 1, d_max = inf }\n", 2,
               "component[1].psd.d_max", "finite");
  expect_error("[[component]]\npsd = { type = \"rrsb\", d_prime = 25, n = nan, d_min = 1, d_max = 125 }\n", 2, "component[1].psd.n",
               "finite");
  expect_error("[[component]]\npsd = { type = \"discrete\", diameters = [1, -2], shares = [50, 50] }\n", 2,
               "component[1].psd.diameters[2]", "must be positive");
  // non-monotone curves and sizes; elements on their own lines are reported at their line
  expect_error("[[component]]\npsd = { type = \"sieve\", sizes = [1, 4, 2], passing = [10, 50, 100] }\n", 2,
               "component[1].psd.sizes", "sizes must increase");
  expect_error("[[component]]\npsd = { type = \"sieve\", sizes = [1, 2, 4], passing = [\n  10,\n  5,\n  100] }\n", 4,
               "component[1].psd.passing", "must not decrease");
  expect_error("[[component]]\npsd = { type = \"sieve\", sizes = [1, 2, 4], passing = [10, 50, 90] }\n", 2, "component[1].psd.passing",
               "end at 100");
  expect_error("[[component]]\npsd = { type = \"sieve\", sizes = [1, 2], passing = [0, 100], d_min = 1 }\n", 2,
               "component[1].psd.d_min", "below the first size");
  // d_min ≥ d_max
  expect_error("[[component]]\npsd = { type = \"rrsb\", d_prime = 25, n = 1.1, d_min = 10, d_max = 5 }\n", 2,
               "component[1].psd.d_min", "must be below d_max");
  expect_error("[[component]]\npsd = { type = \"funk_dinger\", q = 0.25, d_min = 4, d_max = 4 }\n", 2, "component[1].psd.d_min",
               "must be below d_max");
  // missing density with mass shares
  expect_error("[[component]]\nshare = 50\n" + rrsb + "[[component]]\ndensity = 3\nshare = 50\n" + rrsb, 1, "component[1].density",
               "needed to convert mass shares");
  // eigen densities outside (0, 1)
  expect_error("[[component]]\neigen_density = 1.2\n" + rrsb, 2, "component[1].eigen_density", "(0, 1)");
  expect_error("[[component]]\npsd = { type = \"discrete\", diameters = [1, 2], shares = [50, 50], eigen_densities = [0.6, 1.0] }\n", 2,
               "component[1].psd.eigen_densities[2]", "(0, 1)");
  // empty mixture
  expect_error("name = \"nothing\"\nunit = \"mm\"\n", 1, "component", "no components");
  // a law with no mass inside its truncation
  expect_error("[[component]]\n\npsd = { type = \"rrsb\", d_prime = 1, n = 5, d_min = 100, d_max = 200 }\n", 3, "component[1].psd",
               "no mass");
  // TOML syntax errors, with their line
  expect_error("name = \"x\"\n\nunit = \"mm\n[[component]]\n", 3, "TOML syntax", "");
  expect_error("[[component]]\nshare = 100\nshare = 100\n", 3, "TOML syntax", "");
}

TEST_CASE("mixture: zero-volume and empty mixtures built in code are rejected") {
  Mixture m;
  CHECK_THROWS_AS(size_classes(m), std::invalid_argument);
  m.components = {discrete_component("a", 2.5, 0, {1.0}, {100}), discrete_component("b", 2.5, 0, {2.0}, {100})};
  CHECK_THROWS_WITH_AS(component_volume_shares(m), doctest::Contains("zero solid volume"), std::invalid_argument);
  m.components[0].share = 50;
  m.components[1].share = 50;
  m.components[1].density.reset();
  CHECK_THROWS_WITH_AS(size_classes(m), doctest::Contains("density"), std::invalid_argument);
  CHECK(std::string(to_string(PsdLaw::funk_dinger)) == "funk_dinger");
  CHECK(std::string(to_string(ShareBasis::number)) == "number");
}

TEST_CASE("mixture: unit spellings and defaults and a missing file") {
  const Mixture m = parse_text("unit = \"\xC2\xB5m\"\n[[component]]\npsd = { type = \"discrete\", diameters = [3], shares = [100] }\n",
                               "micro.toml");
  CHECK(m.unit == "um");
  CHECK(m.name == "micro");  // the file's stem
  CHECK(m.share_basis == ShareBasis::mass);
  CHECK(m.classes_per_decade == 20);
  CHECK(m.components[0].share == 100);  // one component may omit its share
  CHECK(m.components[0].name == "component 1");
  CHECK(m.components[0].line == 2);
  try {
    (void)io::read_mixture_file(temp_dir() / "does_not_exist.toml");
    FAIL("no error");
  } catch (const InputError& e) {
    CHECK(std::string(e.what()).find("does_not_exist.toml: file: cannot open") != std::string::npos);
  }
  // parse_mixture names the given source in its messages
  CHECK_THROWS_WITH_AS(io::parse_mixture("x = 1\n", "inline.toml"), doctest::Contains("inline.toml:1: x: unknown key"), InputError);
}

TEST_CASE("mixture: every example parses and discretises") {
  const fs::path dir = fs::path(RESOS_SOURCE_DIR) / "examples";
  std::map<std::string, Mixture> all;
  for (const auto& e : fs::directory_iterator(dir)) {
    if (e.path().extension() != ".toml") continue;
    CAPTURE(e.path().string());
    Mixture m;
    REQUIRE_NOTHROW(m = io::read_mixture_file(e.path()));
    const auto classes = size_classes(m);
    CHECK(!classes.empty());
    CHECK(total_volume(classes) == doctest::Approx(1.0));
    const auto nd = number_distribution(classes);
    CHECK(std::accumulate(nd.probability.begin(), nd.probability.end(), 0.0) == doctest::Approx(1.0));
    all[e.path().stem().string()] = m;
  }
  for (const char* name : {"fuller1", "fuller2", "fuller3", "bidisperse1", "bidisperse2", "tridisperse", "concrete_wide",
                           "fuller_curve", "cement_rrsb", "monodisperse", "lognormal_0.2", "lognormal_0.3", "rrsb_ratio100",
                           "rrsb_ratio1000", "cement_laser"})
    CHECK_MESSAGE(all.count(name) == 1, name);

  // concrete_wide: v_c = (w/ρ)/Σ(w/ρ) with 12.5/2.3, 25/3.1, 62.5/2.6
  const Mixture& cw = all.at("concrete_wide");
  const double a = 12.5 / 2.3, b = 25 / 3.1, c = 62.5 / 2.6;
  const auto v = component_volume_shares(cw);
  CHECK(v[0] == doctest::Approx(a / (a + b + c)));
  CHECK(v[2] == doctest::Approx(c / (a + b + c)));
  const auto k = size_classes(cw);
  CHECK(k.front().lower == doctest::Approx(0.1));
  CHECK(k.back().diameter == doctest::Approx(1000));
  CHECK(k.size() == 67 + 42 + 20);  // ⌈20·3.301⌉, ⌈20·2.097⌉, 20·1

  CHECK(size_classes(all.at("rrsb_ratio1000")).back().diameter / size_classes(all.at("rrsb_ratio1000")).front().lower == doctest::Approx(1000));
  CHECK(size_classes(all.at("monodisperse")).size() == 1);

  // lognormal examples: relative standard deviation of the radii of the discretised number
  // distribution is the advertised δ; skewness as in the file's comment
  for (auto [name, delta, skew] : {std::tuple{"lognormal_0.2", 0.2, 0.603}, std::tuple{"lognormal_0.3", 0.3, 0.916}}) {
    const auto nd = number_distribution(all.at(name));
    double mean = 0, var = 0, m3 = 0;
    for (std::size_t i = 0; i < nd.size(); ++i) mean += nd.probability[i] * nd.diameter[i];
    for (std::size_t i = 0; i < nd.size(); ++i) {
      const double dd = nd.diameter[i] - mean;
      var += nd.probability[i] * dd * dd;
      m3 += nd.probability[i] * dd * dd * dd;
    }
    CAPTURE(name);
    CHECK(std::sqrt(var) / mean == doctest::Approx(delta).epsilon(0.002));
    CHECK(m3 / std::pow(var, 1.5) == doctest::Approx(skew).epsilon(0.005));
  }
}

TEST_CASE("mixture: glass-bead examples match the validation data") {
  // independent reader of data/validation/glass_beads_*.csv
  auto rows = [](const fs::path& p) {
    std::vector<std::vector<std::string>> out;
    std::ifstream in(p);
    REQUIRE(in);
    std::string line;
    bool header = true;
    while (std::getline(in, line)) {
      if (line.empty() || line[0] == '#') continue;
      if (header) { header = false; continue; }
      std::vector<std::string> f;
      std::stringstream ss(line);
      for (std::string x; std::getline(ss, x, ',');) f.push_back(x);
      out.push_back(f);
    }
    return out;
  };
  const fs::path val = fs::path(RESOS_SOURCE_DIR) / "data" / "validation";
  std::map<double, double> eigen;
  for (const auto& r : rows(val / "glass_beads_eigen_density.csv")) eigen[std::stod(r[0])] = std::stod(r[1]);
  std::map<std::string, std::vector<std::pair<double, double>>> comp;
  for (const auto& r : rows(val / "glass_beads_composition.csv")) comp[r[0]].push_back({std::stod(r[1]), std::stod(r[2])});
  REQUIRE(comp.size() == 6);
  for (const auto& [name, beads] : comp) {
    std::string file = name;
    std::transform(file.begin(), file.end(), file.begin(), [](unsigned char ch) { return std::tolower(ch); });
    CAPTURE(file);
    const Mixture m = io::read_mixture_file(fs::path(RESOS_SOURCE_DIR) / "examples" / (file + ".toml"));
    CHECK(m.name == name);
    CHECK(m.unit == "mm");
    REQUIRE(m.components.size() == 1);
    CHECK(m.components[0].density.value() == 2.5);
    const auto k = size_classes(m);
    REQUIRE(k.size() == beads.size());
    double sum = 0;
    for (const auto& bd : beads) sum += bd.second;
    for (std::size_t i = 0; i < k.size(); ++i) {
      CHECK(k[i].diameter == beads[i].first);
      CHECK(k[i].volume_fraction == doctest::Approx(beads[i].second / sum));
      CHECK(k[i].eigen_density.value() == eigen.at(beads[i].first));
    }
  }
}

TEST_CASE("mixture: any edit of an example gives a mixture or an InputError") {
  // Drop each line of each example in turn, and cut each example after each line: the reader
  // must return a mixture that discretises, or throw InputError naming the file - nothing else.
  const fs::path dir = fs::path(RESOS_SOURCE_DIR) / "examples";
  int parsed = 0, rejected = 0;
  for (const auto& e : fs::directory_iterator(dir)) {
    if (e.path().extension() != ".toml") continue;
    std::ifstream in(e.path());
    std::vector<std::string> lines;
    for (std::string l; std::getline(in, l);) lines.push_back(l);
    const std::string source = e.path().string();  // CSV paths resolve next to the example
    for (std::size_t drop = 0; drop < 2 * lines.size(); ++drop) {
      std::string text;
      for (std::size_t i = 0; i < lines.size(); ++i)
        if (drop < lines.size() ? i != drop : i <= drop - lines.size()) text += lines[i] + "\n";
      CAPTURE(text);
      try {
        const Mixture m = io::parse_mixture(text, source);
        CHECK(total_volume(size_classes(m)) == doctest::Approx(1.0));
        ++parsed;
      } catch (const InputError& err) {
        CHECK(std::string(err.what()).rfind(source + ":", 0) == 0);
        ++rejected;
      }
    }
  }
  CHECK(parsed > 0);
  CHECK(rejected > 0);
}

TEST_CASE("number distribution: a class whose share underflows to zero is dropped, the others keep their shares") {
  // 1e-300 against 1e300: a share of 1e-600, below the smallest double (a law's far tail).
  const NumberDistribution psd = make_number_distribution({1.0, 2.0, 3.0}, {1e300, 1e-300, 3e300});
  REQUIRE(psd.size() == 2);
  CHECK(psd.diameter[0] == 1.0);
  CHECK(psd.diameter[1] == 3.0);
  CHECK(psd.probability[0] == doctest::Approx(0.25));
  CHECK(psd.probability[1] == doctest::Approx(0.75));
  for (double p : psd.probability) CHECK(p > 0.0);
}
