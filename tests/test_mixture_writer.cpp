// io/mixture_writer: every example mixture written and read back gives the same mixture.
#include <doctest/doctest.h>

#include <filesystem>
#include <string>

#include "io/mixture_file.hpp"
#include "io/mixture_writer.hpp"
#include "tests/test_support.hpp"

using namespace resos;

namespace {

void check_same_psd(const PsdSpec& a, const PsdSpec& b) {
  CHECK(a.law == b.law);
  CHECK(a.basis == b.basis);
  CHECK(a.diameters == b.diameters);
  CHECK(a.shares == b.shares);
  CHECK(a.eigen_densities == b.eigen_densities);
  CHECK(a.sizes == b.sizes);
  CHECK(a.passing == b.passing);
  CHECK(a.d_prime == b.d_prime);
  CHECK(a.n == b.n);
  CHECK(a.median == b.median);
  CHECK(a.sigma == b.sigma);
  CHECK(a.q == b.q);
  CHECK(a.d_min == b.d_min);
  CHECK(a.d_max == b.d_max);
  CHECK(a.classes_per_decade == b.classes_per_decade);
}

void check_same(const Mixture& a, const Mixture& b) {
  CHECK(a.name == b.name);
  CHECK(a.unit == b.unit);
  CHECK(a.share_basis == b.share_basis);
  CHECK(a.classes_per_decade == b.classes_per_decade);
  REQUIRE(a.components.size() == b.components.size());
  for (std::size_t c = 0; c < a.components.size(); ++c) {
    CHECK(a.components[c].name == b.components[c].name);
    CHECK(a.components[c].density == b.components[c].density);
    CHECK(a.components[c].share == b.components[c].share);
    CHECK(a.components[c].eigen_density == b.components[c].eigen_density);
    check_same_psd(a.components[c].psd, b.components[c].psd);
  }
}

}  // namespace

TEST_CASE("mixture_writer: every example mixture reads back the same, numbers exactly") {
  int files = 0;
  for (const auto& entry : std::filesystem::directory_iterator(std::string(RESOS_SOURCE_DIR) + "/examples")) {
    if (entry.path().extension() != ".toml") continue;
    CAPTURE(entry.path().string());
    const Mixture m = io::read_mixture_file(entry.path());
    const std::string text = io::mixture_toml(m, "written by the test\nsecond line");
    CHECK(text.starts_with("# written by the test\n# second line\n"));
    check_same(m, io::parse_mixture(text, "written.toml"));
    ++files;
  }
  CHECK(files >= 10);
}

TEST_CASE("mixture_writer: names with quotes and control characters, shares of zero, written atomically") {
  Mixture m = io::parse_mixture(R"(
name = "a \"quoted\" name\\"
share_basis = "volume"
[[component]]
name = "tab\there"
share = 0
psd = { type = "andreasen", q = 0.37, d_max = 2.5 }
[[component]]
name = "b"
share = 100
eigen_density = 0.61
psd = { type = "sieve", sizes = [0.1, 0.2, 0.4], passing = [10, 60, 100], d_min = 0.05 }
)",
                                 "odd.toml");
  resos_test::TempDir dir("writer");
  const std::filesystem::path file = dir.path / "best.toml";
  io::write_mixture_file(file, m);
  check_same(m, io::read_mixture_file(file));
  CHECK(dir.entries() == std::set<std::string>{"best.toml"});
}
