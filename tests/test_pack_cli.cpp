// `resos pack` end to end (docs/cli.md): the JSON contract, snapshots read back by the
// independent checker (scripts/check_snapshot.py, h5py), and bad input.
#include <doctest/doctest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <set>
#include <sstream>
#include <string>

#include <nlohmann/json.hpp>

#include "kernels/packing.hpp"
#include "tests/test_support.hpp"

#ifdef RESOS_BINARY

namespace fs = std::filesystem;
using resos_test::read_text;
using resos_test::TempDir;
using resos_test::Run;
using resos_test::run;
using json = nlohmann::json;

namespace {

std::string pack_command(const std::string& mixture, const std::string& args) {
  return std::string(RESOS_BINARY) + " pack '" + mixture + "' " + args;
}

std::string example(const std::string& name) { return std::string(RESOS_SOURCE_DIR) + "/examples/" + name; }

json read_json(const fs::path& p) {
  std::ifstream in(p);
  return json::parse(in);
}

long lines(const std::string& s) { return std::count(s.begin(), s.end(), '\n') + (!s.empty() && s.back() != '\n'); }

bool has_h5py() {
  static const bool has = std::system("/usr/bin/python3 -c 'import h5py, numpy' > /dev/null 2>&1") == 0;
  return has;
}

// Writes a mixture file with the given text.
fs::path write_mixture(const fs::path& dir, const std::string& name, const std::string& text) {
  const fs::path p = dir / name;
  std::ofstream(p) << text;
  return p;
}

// Bad input must leave no output under the final names (and no temporary either).
void check_no_output(const TempDir& dir, const std::set<std::string>& inputs) {
  CHECK_FALSE(fs::exists(dir.path / "out.json"));
  CHECK_FALSE(fs::exists(dir.path / "out.h5"));
  CHECK_FALSE(fs::exists(dir.path / "out.xdmf"));
  CHECK(dir.entries() == inputs);
}

}  // namespace

TEST_CASE("pack_cli: the JSON holds the contract keys, φ = sphere volume / L³, reproducible from the seed") {
  TempDir dir("json");
  const std::string args = "--n 300 --seed 7 --threads 1 --accuracy fast --quiet --json '" + (dir.path / "out.json").string() + "'";
  const Run r = run(pack_command(example("monodisperse.toml"), args), dir.path);
  REQUIRE_MESSAGE(r.status == 0, r.err);
  CHECK(r.out.empty());  // --quiet
  const json j = read_json(dir.path / "out.json");
  for (const char* key : {"packing_density", "n", "max_relative_overlap", "seconds", "seed"}) {
    CAPTURE(key);
    CHECK(j.contains(key));
  }
  CHECK(j.at("n").get<long>() == 300);
  CHECK(j.at("seed").get<long>() == 7);
  const double phi = j.at("packing_density").get<double>();
  CHECK(phi > 0.6);  // equal spheres jam near 0.64 (data/validation/README.md)
  CHECK(phi < 0.66);
  const double overlap = j.at("max_relative_overlap").get<double>();
  CHECK(overlap >= 0);
  CHECK(overlap <= 1e-4);
  CHECK(j.at("seconds").get<double>() > 0);
  CHECK_FALSE(j.at("reached_target").get<bool>());
  // φ from the file's own numbers: 300 spheres of d = 1 mm in a cube of edge L.
  const double L = j.at("box_length").get<double>();
  const double volume = 300 * std::numbers::pi / 6;
  CHECK(j.at("sphere_volume").get<double>() == doctest::Approx(volume).epsilon(1e-12));
  CHECK(j.at("container_volume").get<double>() == doctest::Approx(L * L * L).epsilon(1e-12));
  CHECK(phi == doctest::Approx(volume / (L * L * L)).epsilon(1e-12));
  CHECK(j.at("d_max").get<double>() == 1.0);
  CHECK(j.at("dmax_over_l").get<double>() == doctest::Approx(1.0 / L).epsilon(1e-12));
  CHECK(dir.entries() == std::set<std::string>{"out.json"});
  // The protocol's settings are recorded with the result.
  CHECK(j.at("options").at("initial_density").get<double>() == 0.70);
  CHECK(j.at("options").at("max_kicks").get<int>() == 8);
  // The same protocol block as estimate --json and the resume fingerprint (io::to_json(PackingOptions)).
  const resos::kernels::PackingOptions defaults;
  CHECK(j.at("options").at("refine_budget").get<long>() == defaults.refine_budget);
  CHECK(j.at("options").at("jam_ratio").get<double>() == defaults.jam_ratio);
  CHECK(j.at("options").at("max_steps").get<long>() == defaults.max_steps);
  CHECK(j.at("options").at("accuracy").get<std::string>() == "fast");
  // No annealed settle by default; the weighted contact law.
  CHECK(j.at("options").at("anneal").get<std::string>() == "off");
  CHECK(j.at("options").at("contact_law").get<std::string>() == "weighted");
  CHECK_FALSE(j.at("annealed").get<bool>());
  CHECK(j.at("polydispersity").get<double>() == 0.0);

  // The same seed and thread count: the same packing to the last digit; another seed differs.
  const Run again = run(pack_command(example("monodisperse.toml"), args), dir.path);
  REQUIRE(again.status == 0);
  const json k = read_json(dir.path / "out.json");
  CHECK(k.at("packing_density").get<double>() == phi);
  CHECK(k.at("box_length").get<double>() == L);
  CHECK(k.at("steps").get<long>() == j.at("steps").get<long>());
  CHECK(j.at("neighbour_updates").get<long>() >= 0);
  CHECK(k.at("neighbour_updates").get<long>() == j.at("neighbour_updates").get<long>());
  const Run other = run(pack_command(example("monodisperse.toml"), "--n 300 --seed 8 --threads 1 --accuracy fast --quiet --json '" +
                                                                     (dir.path / "out.json").string() + "'"),
                        dir.path);
  REQUIRE(other.status == 0);
  CHECK(read_json(dir.path / "out.json").at("packing_density").get<double>() != phi);
}

TEST_CASE("pack_cli: --snapshot writes .h5 + .xdmf that the independent checker validates, same φ as the JSON") {
  if (!has_h5py()) {
    MESSAGE("skipped: /usr/bin/python3 has no h5py");
    return;
  }
  TempDir dir("snapshot");
  const fs::path h5 = dir.path / "out.h5";
  const std::string args = "--n 400 --seed 3 --threads 1 --accuracy fast --quiet --json '" + (dir.path / "out.json").string() +
                           "' --snapshot '" + h5.string() + "'";
  const Run r = run(pack_command(example("lognormal_0.2.toml"), args), dir.path);
  REQUIRE_MESSAGE(r.status == 0, r.err);
  CHECK(dir.entries() == std::set<std::string>{"out.h5", "out.json", "out.xdmf"});  // no temporaries left
  const json j = read_json(dir.path / "out.json");
  const Run check = run("/usr/bin/python3 '" + std::string(RESOS_SOURCE_DIR) + "/scripts/check_snapshot.py' '" + h5.string() +
                            "' --max-overlap 1e-4",
                        dir.path);
  REQUIRE_MESSAGE(check.status == 0, check.err);
  const json c = json::parse(check.out);
  CHECK(c.at("n").get<long>() == 400);
  CHECK(c.at("box_length").get<double>() == doctest::Approx(j.at("box_length").get<double>()).epsilon(1e-14));
  // φ recomputed by h5py from the stored radii and box equals the engine's.
  CHECK(c.at("packing_density").get<double>() == doctest::Approx(j.at("packing_density").get<double>()).epsilon(1e-12));
  // The brute-force overlap of the stored spheres equals the engine's independent check.
  CHECK(c.at("max_relative_overlap").get<double>() <= 1e-4);
  CHECK(c.at("max_relative_overlap").get<double>() ==
        doctest::Approx(j.at("max_relative_overlap").get<double>()).epsilon(1e-9).scale(1e-12));
  CHECK(c.at("pair_search").get<std::string>() == "brute force");
  CHECK(c.at("minimum_image_valid").get<bool>());
  CHECK(c.at("xdmf").get<std::string>() == "ok");
  CHECK(c.at("unit").get<std::string>() == "mm");
  CHECK(c.at("d_max_over_L").get<double>() == doctest::Approx(j.at("dmax_over_l").get<double>()).epsilon(1e-12));
}

TEST_CASE("pack_cli: --target stops at the first valid state at or above it and says so") {
  TempDir dir("target");
  const Run r = run(pack_command(example("monodisperse.toml"), "--n 300 --seed 5 --threads 1 --target 0.55 --quiet --json '" +
                                                                 (dir.path / "out.json").string() + "'"),
                    dir.path);
  REQUIRE_MESSAGE(r.status == 0, r.err);
  const json j = read_json(dir.path / "out.json");
  CHECK(j.at("reached_target").get<bool>());
  CHECK(j.at("packing_density").get<double>() >= 0.55);
  CHECK(j.at("packing_density").get<double>() < 0.55 * 1.005);
  CHECK(j.at("max_relative_overlap").get<double>() <= 1e-4);
}

TEST_CASE("pack_cli: bad input fails with an error and leaves no JSON or snapshot under the final name") {
  TempDir dir("bad");
  const std::string outputs =
      " --n 200 --threads 1 --accuracy fast --quiet --json '" + (dir.path / "out.json").string() + "' --snapshot '" + (dir.path / "out.h5").string() + "'";
  SUBCASE("missing mixture file") {
    const Run r = run(pack_command((dir.path / "missing.toml").string(), outputs), dir.path);
    CHECK(r.status != 0);
    CHECK(r.err.find("missing.toml") != std::string::npos);
    check_no_output(dir, {});
  }
  SUBCASE("TOML syntax error: one line naming the file and line") {
    const fs::path bad = write_mixture(dir.path, "syntax.toml",
                                       "name = \"x\"\nunit = \"mm\"\n[[component]]\nname = \"a\"\ndensity = 2.5\n"
                                       "psd = { type = \"discrete\", diameters = [1.0], shares = [100 }\n");
    const Run r = run(pack_command(bad.string(), outputs), dir.path);
    CHECK(r.status != 0);
    CHECK(lines(r.err) == 1);
    CHECK(r.err.find("resos: error:") == 0);
    CHECK(r.err.find("syntax.toml:6") != std::string::npos);
    check_no_output(dir, {"syntax.toml"});
  }
  SUBCASE("malformed mixture: negative diameter, shares not summing to 100, unknown key") {
    const std::string head = "name = \"x\"\nunit = \"mm\"\n[[component]]\nname = \"a\"\ndensity = 2.5\n";
    for (const std::string& psd : {std::string("psd = { type = \"discrete\", diameters = [1.0, -2.0], shares = [50, 50] }\n"),
                                   std::string("share = 70\npsd = { type = \"discrete\", diameters = [1.0], shares = [100] }\n"),
                                   std::string("psd = { type = \"discrete\", diameters = [1.0], shares = [100], colour = 3 }\n")}) {
      CAPTURE(psd);
      const fs::path bad = write_mixture(dir.path, "mixture.toml", head + psd);
      const Run r = run(pack_command(bad.string(), outputs), dir.path);
      CHECK(r.status != 0);
      CHECK(lines(r.err) == 1);
      CHECK(r.err.find("resos: error:") == 0);
      CHECK(r.err.find("mixture.toml") != std::string::npos);
      check_no_output(dir, {"mixture.toml"});
    }
  }
  SUBCASE("a sample too large for the box names the spheres and what would fit") {
    // Bidisperse2: 6.003 mm beads are 60 % of the mass, about one in 180 spheres; 200 spheres
    // give a box in which one of them cannot fit the minimum-image convention.
    const Run r = run(pack_command(example("bidisperse2.toml"), outputs), dir.path);
    CHECK(r.status != 0);
    CHECK(lines(r.err) == 1);
    CHECK(r.err.find("resos: error:") == 0);
    CHECK(r.err.find("too large") != std::string::npos);
    CHECK(r.err.find("6.003") != std::string::npos);
    CHECK(r.err.find("What would fit") != std::string::npos);
    check_no_output(dir, {});
  }
  SUBCASE("bad option values") {
    for (const std::string bad : {" --n 1", " --overlap 0", " --accuracy sloppy", " --target 2"}) {
      CAPTURE(bad);
      const Run r = run(pack_command(example("monodisperse.toml"), outputs + bad), dir.path);
      CHECK(r.status != 0);
      CHECK_FALSE(r.err.empty());
      check_no_output(dir, {});
    }
  }
}

// docs/cli.md: "non-zero with a one-line error on bad input". Command-line values rejected by
// CLI11's validators in app/cmd_pack.cpp (ExistingFile, Range, IsMember) are reported by CLI11's
// default failure message: two lines ("...\nRun with --help for more information.") without the
// "resos: error:" prefix, exit status 105. Engine/app bug reported to the lead; may_fail until fixed.
TEST_CASE("pack_cli: a missing file or a bad option value is a one-line error") {
  TempDir dir("oneline");
  const std::string outputs = " --n 200 --threads 1 --quiet --json '" + (dir.path / "out.json").string() + "'";
  {
    const Run r = run(pack_command((dir.path / "missing.toml").string(), outputs), dir.path);
    CHECK(r.status != 0);
    CHECK(lines(r.err) == 1);
    CHECK(r.err.find("resos: error:") == 0);
  }
  for (const std::string bad : {" --n 1", " --overlap 0", " --accuracy sloppy", " --initial-density 0.1", " --anneal maybe", " --contact-law soft"}) {
    CAPTURE(bad);
    const Run r = run(pack_command(example("monodisperse.toml"), outputs + bad), dir.path);
    CHECK(r.status != 0);
    CHECK(lines(r.err) == 1);
    CHECK(r.err.find("resos: error:") == 0);
  }
}

TEST_CASE("pack_cli: --anneal and --contact-law are applied and recorded; auto anneals a mixture of sizes") {
  TempDir dir("anneal");
  const fs::path mixture = write_mixture(dir.path, "two.toml", R"(name = "two sizes"
unit = "mm"
share_basis = "volume"
[[component]]
name = "beads"
share = 100
psd = { type = "discrete", basis = "volume", diameters = [1.0, 2.0], shares = [40, 60] }
)");
  const std::string json_at = " --quiet --json '" + (dir.path / "out.json").string() + "'";
  const std::string base = "--n 400 --seed 3 --threads 1 --accuracy fast";
  auto annealed = [&](const std::string& extra) {
    const Run r = run(pack_command(mixture.string(), base + extra + json_at), dir.path);
    REQUIRE_MESSAGE(r.status == 0, r.err);
    const json j = read_json(dir.path / "out.json");
    CHECK(j.at("max_relative_overlap").get<double>() <= 1e-4);
    CHECK(j.at("polydispersity").get<double>() > 0.05);
    return std::make_pair(j.at("annealed").get<bool>(), j.at("options").at("anneal").get<std::string>());
  };
  CHECK(annealed("") == std::make_pair(false, std::string("off")));
  CHECK(annealed(" --anneal auto") == std::make_pair(true, std::string("auto")));
  CHECK(annealed(" --anneal on") == std::make_pair(true, std::string("on")));
  // The contact law changes the packing (not equal spheres), and is recorded.
  auto density = [&](const std::string& extra) {
    const Run r = run(pack_command(mixture.string(), base + extra + json_at), dir.path);
    REQUIRE_MESSAGE(r.status == 0, r.err);
    const json j = read_json(dir.path / "out.json");
    CHECK(j.at("max_relative_overlap").get<double>() <= 1e-4);
    return std::make_pair(j.at("packing_density").get<double>(), j.at("options").at("contact_law").get<std::string>());
  };
  const auto weighted = density(""), plain = density(" --contact-law plain");
  CHECK(weighted.second == "weighted");
  CHECK(plain.second == "plain");
  CHECK(weighted.first != plain.first);
}

#endif  // RESOS_BINARY
