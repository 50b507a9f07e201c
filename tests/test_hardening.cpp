// Hostile input (issue 19): option values out of range or malformed through the real binary,
// mixture values the number distribution cannot hold, setups of the largest sizes allowed
// (their work counted, not timed), and outputs that are not regular files.
#include <doctest/doctest.h>

#include <sys/stat.h>
#include <sys/wait.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <set>
#include <string>
#include <vector>

#include "app/option_checks.hpp"
#include "io/atomic_file.hpp"
#include "io/mixture_file.hpp"
#include "resos/mixture.hpp"
#include "resos/setup.hpp"
#include "tests/test_support.hpp"

namespace fs = std::filesystem;
using resos_test::read_text;
using resos_test::TempDir;
using resos_test::Run;

namespace {

Run run_resos(const std::string& args, const fs::path& dir) {
  return resos_test::run("cd '" + dir.string() + "' && " + RESOS_BINARY + " " + args, dir);
}

std::string example(const std::string& name) { return std::string(RESOS_SOURCE_DIR) + "/examples/" + name; }

// Parses mixture text and returns the InputError's message ("" if it parsed).
std::string mixture_error(const std::string& text) {
  try {
    (void)resos::io::parse_mixture(text, "hostile.toml");
  } catch (const resos::io::InputError& e) {
    return e.what();
  }
  return {};
}

std::string two_discrete(double d1, double d2, double share1 = 50) {
  char text[512];
  std::snprintf(text, sizeof text,
                "share_basis = \"volume\"\n[[component]]\nshare = %.10g\npsd = { type = \"discrete\", diameters = [%.17g], shares = [100] }\n"
                "[[component]]\nshare = %.10g\n[component.psd]\ntype = \"discrete\"\ndiameters = [\n  %.17g ]\nshares = [100]\n",
                share1, d1, 100 - share1, d2);
  return text;
}

}  // namespace

TEST_CASE("hardening: every bad option value is refused by name, value and range (exit 2, no output)") {
  TempDir dir("options");
  const std::string mono = "'" + example("monodisperse.toml") + "'";
  struct Case {
    std::string args, option, value, allowed;
  };
  const std::vector<Case> cases = {
      {"setup " + mono + " --n -5", "--n", "-5", "from 2 to 100000000"},
      {"setup " + mono + " --n 1e23", "--n", "1e23", "whole number"},
      {"setup " + mono + " --n 0x10", "--n", "0x10", "whole number"},
      {"setup " + mono + " --fractions 0", "--fractions", "0", "from 1 to 10000"},
      {"setup " + mono + " --fractions 10001", "--fractions", "10001", "from 1 to 10000"},
      {"setup " + mono + " --active-share nan", "--active-share", "nan", "(0, 1)"},
      {"setup " + mono + " --active-share 1", "--active-share", "1", "(0, 1)"},
      {"setup " + mono + " --beta inf", "--beta", "inf", "finite"},
      {"setup " + mono + " --beta 1e400", "--beta", "1e400", "double"},
      {"setup " + mono + " --boundaries 1,,2", "--boundaries", "1,,2", "empty item"},
      {"setup " + mono + " --boundaries 1,", "--boundaries", "1,", "empty item"},
      {"setup " + mono + " --boundaries 1,-2", "--boundaries", "-2", "(0, inf)"},
      {"setup " + mono + " --dmax-over-l 0.6", "--dmax-over-l", "0.6", "(0, 0.5]"},
      {"setup " + mono + " --density-guess 0", "--density-guess", "0", "(0, 1]"},
      {"setup " + mono + " --boundary-ratio 0.5", "--boundary-ratio", "0.5", "or inf"},
      {"estimate " + mono + " --seed -1", "--seed", "-1", "from 0 to 18446744073709551615"},
      {"estimate " + mono + " --seed 18446744073709551616", "--seed", "18446744073709551616", "from 0 to 18446744073709551615"},
      {"estimate " + mono + " --seed 1e23", "--seed", "1e23", "whole number"},
      {"estimate " + mono + " --n -5", "--n", "-5", "from 2 to 100000000"},
      {"estimate " + mono + " --repeat -1", "--repeat", "-1", "from 1 to 100000"},
      {"estimate " + mono + " --threads -1", "--threads", "-1", "from 0 to 65536"},
      {"estimate " + mono + " --jobs 0", "--jobs", "0", "from 1 to 4096"},
      {"estimate " + mono + " --skip-bound 2", "--skip-bound", "2", "(0, 1]"},
      {"estimate " + mono + " --overlap 1", "--overlap", "1", "(0, 1)"},
      {"estimate " + mono + " --compare both", "--compare", "both", "file"},
      {"pack " + mono + " --n -5", "--n", "-5", "from 2 to 100000000"},
      {"pack " + mono + " --seed -1", "--seed", "-1", "from 0 to 18446744073709551615"},
      {"pack " + mono + " --overlap nan", "--overlap", "nan", "[1e-12, 0.1]"},
      {"pack " + mono + " --target -0.5", "--target", "-0.5", "[0, 1]"},
      {"models " + mono + " --n -5", "--n", "-5", "from 2 to 100000000"},
      {"models " + mono + " --seed 1e23", "--seed", "1e23", "whole number"},
      {"models " + mono + " --K -1", "--K", "-1", "positive number or inf"},
  };
  for (const Case& c : cases) {
    CAPTURE(c.args);
    const Run r = run_resos(c.args + " --json out.json", dir.path);
    CAPTURE(r.err);
    CHECK(r.status == 2);
    CHECK(r.err.find(c.option + ": ") != std::string::npos);
    CHECK(r.err.find(c.value) != std::string::npos);
    CHECK(r.err.find(c.allowed) != std::string::npos);
    CHECK(r.out.empty());
    CHECK_FALSE(fs::exists(dir.path / "out.json"));
  }
}

TEST_CASE("hardening: the edge values themselves are accepted, as the numbers they say") {
  TempDir dir("edges");
  const Run r = run_resos("setup '" + example("monodisperse.toml") + "' --n 2 --json out.json", dir.path);
  REQUIRE_MESSAGE(r.status == 0, r.err);
  CHECK(read_text(dir.path / "out.json").find("\"n\": 2,") != std::string::npos);
  // leading zeros are decimal (CLI11 alone reads 010 as octal 8)
  const Run z = run_resos("setup '" + example("monodisperse.toml") + "' --n 010", dir.path);
  REQUIRE_MESSAGE(z.status == 0, z.err);
  CHECK(z.out.find("N = 10,") != std::string::npos);

  using namespace resos::app::checks;
  std::string text = "18446744073709551615";
  CHECK(seed()(text).empty());
  CHECK(text == "18446744073709551615");
  text = "+7";
  CHECK(seed()(text).empty());
  CHECK(text == "7");
  text = "2^64";
  CHECK_FALSE(seed()(text).empty());
  double x = 0;
  CHECK(parse_real("0.5", 0.0, Bound::open, 0.5, Bound::closed, x).empty());
  CHECK(x == 0.5);
  CHECK_FALSE(parse_real("0.5", 0.0, Bound::open, 0.5, Bound::open, x).empty());
  CHECK_FALSE(parse_real("0x1p-1", 0.0, Bound::open, 1.0, Bound::open, x).empty());
  CHECK_FALSE(parse_real(" 0.5", 0.0, Bound::open, 1.0, Bound::open, x).empty());
  std::vector<double> list;
  CHECK(parse_positive_list("0.5, 1 2,3", list).empty());
  CHECK(list == std::vector<double>{0.5, 1, 2, 3});
  for (const char* bad : {"", " ", ",", ",1", "1,,2", "1, ,2", "1,"}) {
    CAPTURE(bad);
    CHECK_FALSE(parse_positive_list(bad, list).empty());
  }
  CHECK(parse_ratio("INF", x).empty());
  CHECK(std::isinf(x));
}

TEST_CASE("hardening: a component the number distribution cannot hold is an error at its file, line and key") {
  // d = 1e200: d³ overflows, the weight 50/d³ would be 0 and the component vanish (T = 1)
  std::string e = mixture_error(two_discrete(1, 1e200));
  CAPTURE(e);
  CHECK(e.find("hostile.toml:10: component[2].psd.diameters[1]:") == 0);
  CHECK(e.find("1e+200") != std::string::npos);
  // d = 1e-200: d³ underflows, the weight would be infinite
  e = mixture_error(two_discrete(1e-200, 1));
  CHECK(e.find("hostile.toml:4: component[1].psd.diameters[1]:") == 0);
  // both diameters representable, but the size ratio 1e101 leaves the coarse component a number
  // share of 1e-303, below what the number distribution keeps
  e = mixture_error(two_discrete(1e-2, 1e99));
  CHECK(e.find("hostile.toml:10: component[2].psd.diameters[1]:") == 0);
  CHECK(e.find("number share") != std::string::npos);
  CHECK(e.find("size ratio") != std::string::npos);
  // an analytic law reaching too far names d_max
  e = mixture_error("[[component]]\npsd = { type = \"rrsb\", d_prime = 1e150, n = 1, d_min = 1, d_max = 1e160 }\n");
  CHECK(e.find("hostile.toml:2: component[1].psd.d_max:") == 0);
  // a size ratio of 1e30 is far from the limit and still exact: both components are there
  const resos::Mixture ok = resos::io::parse_mixture(two_discrete(1, 1e30), "fine.toml");
  const resos::NumberDistribution psd = resos::number_distribution(ok);
  REQUIRE(psd.size() == 2);
  CHECK(psd.largest() == 1e30);
  CHECK(psd.probability[1] == doctest::Approx(1e-90).epsilon(1e-12));
}

TEST_CASE("hardening: the 1e200 mixture through the binary: exit 1, the key, no output") {
  TempDir dir("mixture");
  std::ofstream(dir.path / "wide.toml") << two_discrete(1, 1e200);
  const Run r = run_resos("setup wide.toml --json out.json", dir.path);
  CAPTURE(r.err);
  CHECK(r.status == 1);
  CHECK(r.err.find("wide.toml:10: component[2].psd.diameters[1]") != std::string::npos);
  CHECK(r.out.empty());
  CHECK_FALSE(fs::exists(dir.path / "out.json"));
}

TEST_CASE("hardening: setups of the largest documented inputs do work in m·log K, not m·K") {
  // The log-normal example at 10 000 classes per decade (10 200 classes), one fraction per class.
  std::string text = read_text(example("lognormal_0.3.toml"));
  const auto at = text.find("classes_per_decade = 100");
  REQUIRE(at != std::string::npos);
  text.replace(at, 24, "classes_per_decade = 10000");
  const resos::NumberDistribution psd = resos::number_distribution(resos::io::parse_mixture(text, "lognormal.toml"));
  REQUIRE(psd.size() > 10000);
  const double K = static_cast<double>(psd.size());
  resos::SetupOptions o;
  o.fraction_per_class = true;
  const resos::Setup s = resos::make_setup(psd, o);
  const auto m = static_cast<double>(s.fractions);
  CHECK(m == K);
  const auto merged = static_cast<double>(std::count_if(s.fraction.begin(), s.fraction.end(), [](const auto& f) { return f.merged; }));
  // each fraction computed once, merged ones twice (the merge loop computed all m after each merge)
  CHECK(static_cast<double>(s.cost.fraction_evaluations) == m + merged);
  // the window searches take a few steps per fraction, not a scan of the K classes
  CHECK(static_cast<double>(s.cost.window_steps) <= 4.0 * m);
  CHECK(static_cast<double>(s.cost.exact_window_tests) <= 0.01 * m);

  // --fractions at its limit with N = 100: most fractions hold under one active sphere and merge
  resos::SetupOptions f;
  f.fractions = resos::max_fractions;
  f.n = 100;
  const resos::Setup g = resos::make_setup(psd, f);
  const auto gm = std::count_if(g.fraction.begin(), g.fraction.end(), [](const auto& x) { return x.merged; });
  CHECK(gm > 1000);
  CHECK(g.cost.fraction_evaluations == g.fraction.size() + static_cast<std::size_t>(gm));
  CHECK(g.cost.window_steps <= 4 * g.fraction.size());
  double total = 0;
  for (const auto* x : g.nonempty()) total += x->p;
  CHECK(total == doctest::Approx(1.0));  // merging moves shares, loses none
}

TEST_CASE("hardening: the bounds on the fraction count are errors naming the option") {
  std::vector<double> d, w;
  for (std::size_t k = 0; k <= resos::max_fractions_per_class; ++k) d.push_back(1.0 + 1e-4 * static_cast<double>(k)), w.push_back(1.0);
  const resos::NumberDistribution psd = resos::make_number_distribution(d, w);
  resos::SetupOptions o;
  o.fraction_per_class = true;
  try {
    (void)resos::make_setup(psd, o);
    FAIL("a setup of 20 001 per-class fractions was accepted");
  } catch (const std::invalid_argument& e) {
    const std::string what = e.what();
    CHECK(what.find("--fraction-per-class: the number distribution has 20001 classes") != std::string::npos);
    CHECK(what.find("classes_per_decade") != std::string::npos);
  }
  resos::SetupOptions u;
  for (int k = 1; k <= resos::max_fractions; ++k) u.boundaries.push_back(1.0 + 1e-4 * k);
  CHECK_THROWS_WITH_AS((void)resos::make_setup(psd, u), doctest::Contains("--boundaries: 10000 boundaries"), std::invalid_argument);
  u.boundaries.pop_back();
  CHECK(resos::make_setup(psd, u).fractions == resos::max_fractions);
}

TEST_CASE("hardening: outputs refuse what is not a regular file and report the errno of the failed step") {
  TempDir dir("outputs");
  const fs::path folder = dir.path / "folder";
  fs::create_directories(folder);
  const fs::path fifo = dir.path / "fifo";
  REQUIRE(::mkfifo(fifo.c_str(), 0600) == 0);
  auto message = [](const fs::path& p) {
    try {
      resos::io::write_text_atomically(p, "{}\n");
    } catch (const std::exception& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  CHECK(message(folder).find("it exists and is a folder, not a regular file") != std::string::npos);
  CHECK(message(fifo).find("it exists and is a FIFO, not a regular file") != std::string::npos);
  CHECK(fs::is_directory(folder));
  CHECK(fs::is_fifo(fifo));
  // a folder that does not exist: the step and its errno text, not "Success"
  const std::string missing = message(dir.path / "no" / "out.json");
  CHECK(missing.find("creating") != std::string::npos);
  CHECK(missing.find("No such file or directory") != std::string::npos);
  CHECK(dir.entries() == std::set<std::string>{"folder", "fifo"});  // no temporary left behind
  CHECK(message(dir.path / "out.json").empty());
  CHECK(read_text(dir.path / "out.json") == "{}\n");

  // through the binary: refused when the option is parsed, before any work
  for (const std::string target : {"folder", "fifo"}) {
    const Run r = run_resos("setup '" + example("monodisperse.toml") + "' --json " + target, dir.path);
    CAPTURE(r.err);
    CHECK(r.status == 2);
    CHECK(r.err.find("--json: cannot write " + target + ": it exists and is a") != std::string::npos);
    CHECK(r.err.find("Success") == std::string::npos);
    CHECK(r.out.empty());
  }
  // pack --snapshot FILE.h5 writes FILE.xdmf beside it: that one is checked too
  fs::create_directories(dir.path / "snap.xdmf");
  const Run s = run_resos("pack '" + example("monodisperse.toml") + "' --n 10 --snapshot snap.h5", dir.path);
  CAPTURE(s.err);
  CHECK(s.status == 2);
  CHECK(s.err.find("--snapshot: cannot write snap.xdmf: it exists and is a folder") != std::string::npos);
  CHECK_FALSE(fs::exists(dir.path / "snap.h5"));
}
