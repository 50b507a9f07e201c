// `resos optimise` end to end (docs/optimise.md): a small real run with its JSON, the optimal
// mixture file and the resume directory, and every bad input of the issue: one line naming the
// option, a non-zero exit, no output file.
#include <doctest/doctest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <string>

#include <nlohmann/json.hpp>

#include "io/mixture_file.hpp"
#include "tests/test_support.hpp"

#ifdef RESOS_BINARY

namespace fs = std::filesystem;
using json = nlohmann::json;
using resos_test::run;
using resos_test::TempDir;

namespace {

// Two bead sizes as two components, with measured eigen-densities for --eigen file.
fs::path write_pair(const fs::path& dir) {
  const fs::path file = dir / "pair.toml";
  std::ofstream(file) << R"(name = "pair"
share_basis = "volume"
[[component]]
name = "fine"
share = 40
eigen_density = 0.64
psd = { type = "discrete", diameters = [1], shares = [100] }
[[component]]
name = "coarse"
share = 60
eigen_density = 0.64
psd = { type = "discrete", diameters = [2.5], shares = [100] }
)";
  return file;
}

std::string optimise(const fs::path& mixture, const std::string& args) {
  return std::string(RESOS_BINARY) + " optimise '" + mixture.string() + "' --n 300 --repeat 2 --threads 1 --eigen file --quiet " + args;
}

}  // namespace

TEST_CASE("optimise_cli: a small run writes its JSON and the optimal mixture, and resumes every evaluation") {
  TempDir dir("optimise");
  const fs::path mixture = write_pair(dir.path);
  const std::string outputs = " --evaluations 3 --resume '" + (dir.path / "kept").string() + "' --json '" + (dir.path / "r.json").string() +
                              "' --out '" + (dir.path / "best.toml").string() + "'";
  const resos_test::Run first = run(optimise(mixture, outputs), dir.path);
  REQUIRE_MESSAGE(first.status == 0, first.err);
  const json j = json::parse(resos_test::read_text(dir.path / "r.json"));
  CHECK(j["command"] == "optimise");
  REQUIRE(j["members"].size() == 2);
  CHECK(j["members"][1]["name"] == "coarse");
  REQUIRE(j["evaluations"].size() == 3);
  for (const json& e : j["evaluations"]) {
    CHECK(e["density"].get<double>() > 0.5);
    CHECK(e["density"].get<double>() < 0.9);
    CHECK(e["shares"][0].get<double>() + e["shares"][1].get<double>() == doctest::Approx(100));
    CHECK_FALSE(e["resumed"].get<bool>());
  }
  CHECK(j["evaluations"][0]["shares"] == j["surrogate"]["optimum"]["shares"]);  // the first candidate is CPM's optimum
  const resos::Mixture best = resos::io::read_mixture_file(dir.path / "best.toml");
  CHECK(best.components[0].share == doctest::Approx(j["optimum"]["shares"][0].get<double>()));
  CHECK(best.components[1].share == doctest::Approx(j["optimum"]["shares"][1].get<double>()));

  const resos_test::Run again = run(optimise(mixture, outputs), dir.path);
  REQUIRE_MESSAGE(again.status == 0, again.err);
  const json k = json::parse(resos_test::read_text(dir.path / "r.json"));
  REQUIRE(k["evaluations"].size() == 3);
  for (std::size_t e = 0; e < 3; ++e) {
    CHECK(k["evaluations"][e]["resumed"].get<bool>());
    CHECK(k["evaluations"][e]["density"] == j["evaluations"][e]["density"]);
  }
}

TEST_CASE("optimise_cli: bad input is one line naming the option, a non-zero exit and no output file") {
  TempDir dir("optimise_bad");
  const fs::path mixture = write_pair(dir.path);
  const std::string outputs = " --json '" + (dir.path / "r.json").string() + "' --out '" + (dir.path / "best.toml").string() + "' --no-resume";
  const std::pair<std::string, std::string> cases[] = {
      {"--bounds fine=-5:40", "--bounds"},
      {"--bounds fine=10:140", "--bounds"},
      {"--vary fine,sand", "--vary sand"},
      {"--bounds fine=0:20 --bounds coarse=0:20", "--bounds"},
      {"--vary fine", "--vary"},
      {"--budget 0", "--budget"},
      {"--plot '" + (dir.path / "d.pdf").string() + "'", "--plot"},
  };
  for (const auto& [args, option] : cases) {
    CAPTURE(args);
    const resos_test::Run r = run(optimise(mixture, args + outputs), dir.path);
    CHECK(r.status != 0);
    CHECK(r.err.find(option) != std::string::npos);
    CHECK(std::count(r.err.begin(), r.err.end(), '\n') == 1);
    CHECK_FALSE(fs::exists(dir.path / "r.json"));
    CHECK_FALSE(fs::exists(dir.path / "best.toml"));
  }
  CHECK(dir.entries() == std::set<std::string>{"pair.toml"});
}

#endif
