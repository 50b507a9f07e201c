// Snapshots (H5MD 1.1 + XDMF) and JSON files, read back by independent readers: h5py through
// /usr/bin/python3, h5dump, and scripts/check_snapshot.py.
#include <doctest/doctest.h>

#include <unistd.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <algorithm>
#include <limits>
#include <map>
#include <numbers>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "tests/test_support.hpp"

#include "io/json_file.hpp"
#include "io/snapshot.hpp"

namespace fs = std::filesystem;
using resos_test::read_text;
using resos_test::TempDir;

namespace {


// Shell-quotes a path (the temp paths used here contain no single quote).
std::string quote(const fs::path& path) {
  std::string quoted(1, '\'');
  quoted += path.string();
  quoted += '\'';
  return quoted;
}

// Runs a shell command; returns its exit status and standard output (stderr goes to the log).
std::pair<int, std::string> run(const std::string& command) {
  std::string output;
  FILE* pipe = ::popen(command.c_str(), "r");
  REQUIRE_MESSAGE(pipe != nullptr, "cannot run: " << command);
  std::array<char, 4096> buffer{};
  while (std::size_t got = std::fread(buffer.data(), 1, buffer.size(), pipe)) output.append(buffer.data(), got);
  const int status = ::pclose(pipe);
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, output};
}

bool python_has_h5py() {
  static const bool has = fs::exists("/usr/bin/python3") &&
                          run("/usr/bin/python3 -c 'import h5py, numpy' >/dev/null 2>&1").first == 0;
  return has;
}

void write_text(const fs::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
}

// Ten spheres in a cube of edge 4 mm. Spheres 0 and 1 touch across the periodic boundary in x:
// centre distance 0.3 (minimum image), R0 + R1 = 0.5, so their relative overlap is
// 1 - 0.3/0.5 = 0.4. Spheres 2..9 sit on a line in z, 0.45 apart with d = 0.4: no overlap.
struct TenSpheres {
  std::vector<double> x, y, z, d;
  std::vector<std::uint8_t> active;
  std::vector<std::int32_t> fraction;
  resos::io::Snapshot snapshot;
  TenSpheres() {
    x = {0.1, 3.8};
    y = {2.0, 2.0};
    z = {2.0, 2.0};
    d = {0.5, 0.5};
    for (int k = 2; k < 10; ++k) {
      x.push_back(1.0);
      y.push_back(0.5);
      z.push_back(0.5 + 0.45 * (k - 2));
      d.push_back(0.4 - 0.01 * k);
    }
    for (int i = 0; i < 10; ++i) {
      active.push_back(i < 7 ? 1 : 0);
      fraction.push_back(i % 3);
    }
    snapshot.box_length = 4.0;
    snapshot.x = x;
    snapshot.y = y;
    snapshot.z = z;
    snapshot.diameter = d;
    snapshot.active = active;
    snapshot.fraction = fraction;
    snapshot.unit = "mm";
    snapshot.text_parameters = {{"mixture", "Fuller3 <glass & sand>"}, {"author", "Jane Tester"}, {"command", "pack"}};
    snapshot.number_parameters = {{"seed", 42.0}, {"packing_density", 0.6385}};
  }
  double sphere_volume() const {
    double v = 0.0;
    for (double di : d) v += std::numbers::pi / 6.0 * di * di * di;  // V = π/6 Σ d³
    return v;
  }
};

// Reads the file with h5py and prints what it finds as JSON.
constexpr const char* kH5pyReader = R"PY(
import json, sys
import h5py, numpy as np
import xml.etree.ElementTree as ET
def s(v):
    return v.decode() if isinstance(v, (bytes, np.bytes_)) else str(v)
f = h5py.File(sys.argv[1], "r")
t = f["particles/trajectory"]
out = {
  "version": [int(v) for v in f["h5md"].attrs["version"]],
  "author": s(f["h5md/author"].attrs["name"]),
  "creator": s(f["h5md/creator"].attrs["name"]),
  "creator_version": s(f["h5md/creator"].attrs["version"]),
  "dimension": int(t["box"].attrs["dimension"]),
  "boundary": [s(b) for b in t["box"].attrs["boundary"]],
  "edges_shape": list(t["box/edges/value"].shape),
  "edges": t["box/edges/value"][0].tolist(),
  "edges_step": t["box/edges/step"][()].tolist(),
  "edges_unit": s(t["box/edges/value"].attrs["unit"]),
  "position_shape": list(t["position/value"].shape),
  "position_maxshape": [m if m is not None else -1 for m in t["position/value"].maxshape],
  "position": t["position/value"][0].tolist(),
  "position_step": t["position/step"][()].tolist(),
  "position_time": t["position/time"][()].tolist(),
  "position_has_unit": "unit" in t["position/value"].attrs,
  "string_types": sorted({type(v).__name__ for v in [f["h5md/author"].attrs["name"], f["h5md/creator"].attrs["name"],
                          t["radius"].attrs["unit"], t["box/edges/value"].attrs["unit"], *t["box"].attrs["boundary"]]}),
  "radius": t["radius"][()].tolist(),
  "radius_unit": s(t["radius"].attrs["unit"]),
  "active": t["active"][()].tolist(),
  "active_dtype": str(t["active"].dtype),
  "fraction": t["fraction"][()].tolist(),
  "fraction_dtype": str(t["fraction"].dtype),
  "id": t["id"][()].tolist(),
  "parameters": {k: (s(v[()]) if v.dtype.kind in "SOU" else float(v[()])) for k, v in f["parameters"].items()},
}
x = ET.parse(sys.argv[2]).getroot()
grid = x.find("./Domain/Grid")
out["xdmf_topology"] = grid.find("Topology").get("TopologyType")
out["xdmf_n"] = int(grid.find("Topology").get("NumberOfElements"))
out["xdmf_hdf"] = sorted((d.text.strip(), d.get("Dimensions")) for d in x.iter("DataItem") if d.get("Format") == "HDF")
out["xdmf_attributes"] = sorted((a.get("Name"), a.get("Center")) for a in grid.findall("Attribute"))
geometry = grid.find("Geometry/DataItem")
out["xdmf_geometry"] = [geometry.get("Format"), geometry.get("Dimensions"), geometry.text.strip()]
print(json.dumps(out))
)PY";

}  // namespace

TEST_CASE("snapshot: H5MD layout and values read back by h5py, h5dump and the XDMF sidecar") {
  TempDir dir;
  const TenSpheres spheres;
  const fs::path h5 = dir.path / "packing.h5";
  resos::io::write_snapshot(h5, spheres.snapshot);

  CHECK(resos::io::xdmf_path(h5) == dir.path / "packing.xdmf");
  // Exactly the two outputs, no temporary left behind.
  CHECK(dir.entries() == std::set<std::string>{"packing.h5", "packing.xdmf"});

  SUBCASE("the XDMF sidecar names the dataset paths, N and the whole [1][N][3] positions") {
    const std::string xdmf = read_text(resos::io::xdmf_path(h5));
    CHECK(xdmf.find("TopologyType=\"Polyvertex\" NumberOfElements=\"10\"") != std::string::npos);
    CHECK(xdmf.find("packing.h5:/particles/trajectory/position/value") != std::string::npos);
    // No HyperSlab: ParaView's Xdmf3 reader finds no points through it (tests/python/test_paraview.py).
    CHECK(xdmf.find("HyperSlab") == std::string::npos);
    CHECK(xdmf.find("<Geometry GeometryType=\"XYZ\">\n        <DataItem Dimensions=\"1 10 3\" NumberType=\"Float\"") != std::string::npos);
    for (const char* name : {"radius", "active", "fraction"}) {
      CHECK(xdmf.find(std::string("<Attribute Name=\"") + name + "\" AttributeType=\"Scalar\" Center=\"Node\">") != std::string::npos);
      CHECK(xdmf.find(std::string("packing.h5:/particles/trajectory/") + name + "<") != std::string::npos);
    }
  }

  SUBCASE("h5dump sees the H5MD attributes and the per-particle datasets") {
    REQUIRE_MESSAGE(fs::exists("/usr/bin/h5dump"), "h5dump (hdf5-tools) is needed for this test");
    const auto [status, version] = run("/usr/bin/h5dump -a /h5md/version " + quote(h5));
    REQUIRE(status == 0);
    CHECK(version.find("H5T_STD_I32LE") != std::string::npos);
    CHECK(version.find("(0): 1, 1") != std::string::npos);
    const auto [status_b, boundary] = run("/usr/bin/h5dump -a /particles/trajectory/box/boundary " + quote(h5));
    REQUIRE(status_b == 0);
    CHECK(boundary.find("( 3 )") != std::string::npos);
    CHECK(boundary.find("(0): \"periodic\", \"periodic\", \"periodic\"") != std::string::npos);
    CHECK(boundary.find("STRSIZE H5T_VARIABLE") != std::string::npos);  // variable-length UTF-8 strings
    CHECK(boundary.find("CSET H5T_CSET_UTF8") != std::string::npos);
    const auto [status_r, radius] = run("/usr/bin/h5dump -d /particles/trajectory/radius " + quote(h5));
    REQUIRE(status_r == 0);
    CHECK(radius.find("H5T_IEEE_F64LE") != std::string::npos);
    CHECK(radius.find("(0): 0.25, 0.25, 0.19, 0.185, 0.18,") != std::string::npos);  // d/2
    const auto [status_p, position] = run("/usr/bin/h5dump -H -d /particles/trajectory/position/value " + quote(h5));
    REQUIRE(status_p == 0);
    CHECK(position.find("( 1, 10, 3 ) / ( H5S_UNLIMITED, 10, 3 )") != std::string::npos);
    const auto [status_a, active] = run("/usr/bin/h5dump -d /particles/trajectory/active " + quote(h5));
    REQUIRE(status_a == 0);
    CHECK(active.find("H5T_STD_U8LE") != std::string::npos);
    CHECK(active.find("(0): 1, 1, 1, 1, 1, 1, 1, 0, 0, 0") != std::string::npos);
  }

  SUBCASE("h5py reads every element back with its value") {
    if (!python_has_h5py()) {
      MESSAGE("skipped: /usr/bin/python3 has no h5py (install python3-h5py)");
      return;
    }
    const fs::path script = dir.path / "read.py";
    write_text(script, kH5pyReader);
    const auto [status, output] =
        run("/usr/bin/python3 " + quote(script) + " " + quote(h5) + " " + quote(resos::io::xdmf_path(h5)));
    REQUIRE_MESSAGE(status == 0, output);
    const auto got = nlohmann::json::parse(output);
    CHECK(got["version"] == nlohmann::json({1, 1}));
    CHECK(got["author"] == "Jane Tester");
    CHECK(got["creator"] == "resos");
    CHECK(!got["creator_version"].get<std::string>().empty());
    CHECK(got["dimension"] == 3);
    CHECK(got["boundary"] == nlohmann::json({"periodic", "periodic", "periodic"}));
    CHECK(got["edges_shape"] == nlohmann::json({1, 3}));
    CHECK(got["edges"] == nlohmann::json({4.0, 4.0, 4.0}));
    CHECK(got["edges_step"] == nlohmann::json({0}));
    CHECK(got["edges_unit"] == "mm");
    CHECK(got["position_shape"] == nlohmann::json({1, 10, 3}));
    CHECK(got["position_maxshape"] == nlohmann::json({-1, 10, 3}));  // [variable][N][3]
    CHECK(got["position_step"] == nlohmann::json({0}));
    CHECK(got["position_time"] == nlohmann::json({0.0}));
    CHECK(got["position_has_unit"] == false);  // MDAnalysis refuses units it does not know (docs/outputs.md)
    CHECK(got["string_types"] == nlohmann::json({"str"}));  // text, not bytes
    CHECK(got["radius_unit"] == "mm");
    CHECK(got["active_dtype"] == "uint8");
    CHECK(got["fraction_dtype"] == "int32");
    for (std::size_t i = 0; i < 10; ++i) {
      CAPTURE(i);
      CHECK(got["position"][i][0].get<double>() == spheres.x[i]);  // bit-exact doubles
      CHECK(got["position"][i][1].get<double>() == spheres.y[i]);
      CHECK(got["position"][i][2].get<double>() == spheres.z[i]);
      CHECK(got["radius"][i].get<double>() == spheres.d[i] / 2);
      CHECK(got["active"][i].get<int>() == spheres.active[i]);
      CHECK(got["fraction"][i].get<int>() == spheres.fraction[i]);
      CHECK(got["id"][i].get<std::size_t>() == i);
    }
    CHECK(got["parameters"]["mixture"] == "Fuller3 <glass & sand>");
    CHECK(got["parameters"]["command"] == "pack");
    CHECK(got["parameters"]["seed"] == 42.0);
    CHECK(got["parameters"]["packing_density"] == 0.6385);
    CHECK(got["xdmf_topology"] == "Polyvertex");
    CHECK(got["xdmf_n"] == 10);
    CHECK(got["xdmf_hdf"] == nlohmann::json::parse(R"([
      ["packing.h5:/particles/trajectory/active", "10"],
      ["packing.h5:/particles/trajectory/fraction", "10"],
      ["packing.h5:/particles/trajectory/id", "10"],
      ["packing.h5:/particles/trajectory/position/value", "1 10 3"],
      ["packing.h5:/particles/trajectory/radius", "10"]])"));
    CHECK(got["xdmf_attributes"] == nlohmann::json::parse(R"([["active", "Node"], ["fraction", "Node"], ["radius", "Node"]])"));
    CHECK(got["xdmf_geometry"] == nlohmann::json::parse(R"(["HDF", "1 10 3", "packing.h5:/particles/trajectory/position/value"])"));
  }

  SUBCASE("scripts/check_snapshot.py recomputes density and overlap independently") {
    if (!python_has_h5py()) {
      MESSAGE("skipped: /usr/bin/python3 has no h5py (install python3-h5py)");
      return;
    }
    const fs::path checker = fs::path(RESOS_SOURCE_DIR) / "scripts" / "check_snapshot.py";
    const auto [status, output] = run("/usr/bin/python3 " + quote(checker) + " " + quote(h5));
    REQUIRE_MESSAGE(status == 0, output);
    const auto got = nlohmann::json::parse(output);
    CHECK(got["n"] == 10);
    CHECK(got["box_length"] == 4.0);
    CHECK(got["packing_density"].get<double>() == doctest::Approx(spheres.sphere_volume() / 64.0).epsilon(1e-12));
    CHECK(got["max_relative_overlap"].get<double>() == doctest::Approx(0.4).epsilon(1e-12));  // across the boundary
    CHECK(got["max_overlap_pair"] == nlohmann::json({0, 1}));
    CHECK(got["n_active"] == 7);
    CHECK(got["n_boundary"] == 3);
    CHECK(got["fractions"] == nlohmann::json({0, 1, 2}));
    CHECK(got["xdmf"] == "ok");
    // The same spheres found through the cell grid (forced by a brute-force limit below N).
    const auto [status_grid, grid] = run("/usr/bin/python3 " + quote(checker) + " --brute-force-limit 1 " + quote(h5));
    REQUIRE_MESSAGE(status_grid == 0, grid);
    CHECK(nlohmann::json::parse(grid)["max_relative_overlap"].get<double>() == doctest::Approx(0.4).epsilon(1e-12));
    // --diameters writes the sample back, one diameter per line, in the file's order.
    const fs::path diameters = dir.path / "d.txt";
    REQUIRE(run("/usr/bin/python3 " + quote(checker) + " --diameters " + quote(diameters) + " " + quote(h5) + " >/dev/null").first == 0);
    std::ifstream in(diameters);
    std::vector<double> back;
    for (double d; in >> d;) back.push_back(d);
    REQUIRE(back.size() == spheres.d.size());
    for (std::size_t i = 0; i < back.size(); ++i) CHECK(back[i] == doctest::Approx(spheres.d[i]).epsilon(1e-15));
    // A tolerance below the overlap fails with status 1; a corrupted layout with status 2.
    CHECK(run("/usr/bin/python3 " + quote(checker) + " --max-overlap 1e-4 " + quote(h5) + " >/dev/null 2>&1").first == 1);
    CHECK(run("/usr/bin/python3 -c \"import h5py; h5py.File('" + h5.string() +
              "', 'r+')['h5md'].attrs['version'] = [1, 0]\"").first == 0);
    CHECK(run("/usr/bin/python3 " + quote(checker) + " " + quote(h5) + " >/dev/null 2>&1").first == 2);
  }
}

TEST_CASE("snapshot: optional arrays default to all active, fraction 0, and overwriting replaces the file") {
  TempDir dir;
  TenSpheres spheres;
  spheres.snapshot.active = {};
  spheres.snapshot.fraction = {};
  spheres.snapshot.unit.clear();
  spheres.snapshot.text_parameters.clear();
  spheres.snapshot.number_parameters.clear();
  const fs::path h5 = dir.path / "run.h5";
  resos::io::write_snapshot(h5, spheres.snapshot);
  // Overwrite with the first 4 spheres only.
  spheres.snapshot.x = std::span(spheres.x).first(4);
  spheres.snapshot.y = std::span(spheres.y).first(4);
  spheres.snapshot.z = std::span(spheres.z).first(4);
  spheres.snapshot.diameter = std::span(spheres.d).first(4);
  resos::io::write_snapshot(h5, spheres.snapshot);
  CHECK(dir.entries() == std::set<std::string>{"run.h5", "run.xdmf"});
  CHECK(read_text(dir.path / "run.xdmf").find("NumberOfElements=\"4\"") != std::string::npos);
  REQUIRE(fs::exists("/usr/bin/h5dump"));
  const auto [status, active] = run("/usr/bin/h5dump -d /particles/trajectory/active " + quote(h5));
  REQUIRE(status == 0);
  CHECK(active.find("(0): 1, 1, 1, 1\n") != std::string::npos);
  const auto [status_f, fraction] = run("/usr/bin/h5dump -d /particles/trajectory/fraction " + quote(h5));
  REQUIRE(status_f == 0);
  CHECK(fraction.find("(0): 0, 0, 0, 0\n") != std::string::npos);
  const auto [status_u, header] = run("/usr/bin/h5dump -A " + quote(h5));
  REQUIRE(status_u == 0);
  CHECK(header.find("ATTRIBUTE \"unit\"") == std::string::npos);  // no unit given: none written
}

TEST_CASE("snapshot: errors name the path and leave no file under the final name") {
  TempDir dir;
  TenSpheres spheres;

  SUBCASE("a folder that does not exist") {
    const fs::path h5 = dir.path / "missing" / "packing.h5";
    try {
      resos::io::write_snapshot(h5, spheres.snapshot);
      FAIL("no exception");
    } catch (const std::runtime_error& e) {
      CHECK(std::string(e.what()).find(h5.string()) != std::string::npos);
    }
    CHECK(!fs::exists(dir.path / "missing"));
    CHECK(dir.entries().empty());
  }
  SUBCASE("the sidecar cannot be written: the .h5 is removed too") {
    fs::create_directory(dir.path / "packing.xdmf");  // a folder where the sidecar should go
    const fs::path h5 = dir.path / "packing.h5";
    try {
      resos::io::write_snapshot(h5, spheres.snapshot);
      FAIL("no exception");
    } catch (const std::runtime_error& e) {
      CHECK(std::string(e.what()).find((dir.path / "packing.xdmf").string()) != std::string::npos);
    }
    CHECK(dir.entries() == std::set<std::string>{"packing.xdmf"});
    CHECK(fs::is_directory(dir.path / "packing.xdmf"));
  }
  SUBCASE("inconsistent input is refused before anything is written") {
    const fs::path h5 = dir.path / "bad.h5";
    auto refused = [&](const resos::io::Snapshot& s, const std::string& expected) {
      try {
        resos::io::write_snapshot(h5, s);
        FAIL("no exception for " << expected);
      } catch (const std::invalid_argument& e) {
        const std::string what = e.what();
        CHECK_MESSAGE(what.find(h5.string()) != std::string::npos, what);
        CHECK_MESSAGE(what.find(expected) != std::string::npos, what);
      }
      CHECK(dir.entries().empty());
    };
    auto s = spheres.snapshot;
    s.diameter = std::span(spheres.d).first(9);
    refused(s, "differ in length");
    s = spheres.snapshot;
    s.box_length = 0.0;
    refused(s, "box length");
    s = spheres.snapshot;
    std::vector<double> d = spheres.d;
    d[3] = -1.0;
    s.diameter = d;
    refused(s, "sphere 3");
    s = spheres.snapshot;
    std::vector<double> x = spheres.x;
    x[5] = std::nan("");
    s.x = x;
    refused(s, "sphere 5 has a non-finite position");
    s = spheres.snapshot;
    std::vector<std::uint8_t> active = spheres.active;
    active[2] = 7;
    s.active = active;
    refused(s, "active = 7");
    s = spheres.snapshot;
    s.fraction = std::span(spheres.fraction).first(3);
    refused(s, "fraction has 3 entries");
    s = spheres.snapshot;
    s.number_parameters.push_back({"mixture", 1.0});
    refused(s, "given twice");
    s = spheres.snapshot;
    s.text_parameters.push_back({"a/b", "x"});
    refused(s, "not a valid HDF5 name");
    s = spheres.snapshot;
    s.x = {};
    s.y = {};
    s.z = {};
    s.diameter = {};
    refused(s, "no spheres");
  }
}

TEST_CASE("snapshot: check_snapshot_path refuses, before anything is written, what write_snapshot would") {
  TempDir dir;
  CHECK_NOTHROW(resos::io::check_snapshot_path(dir.path / "fine.h5"));
  CHECK_THROWS_WITH_AS(resos::io::check_snapshot_path(dir.path / "a:b.h5"), doctest::Contains("':'"), std::invalid_argument);
  CHECK_THROWS_WITH_AS(resos::io::check_snapshot_path(dir.path / "x.xdmf"), doctest::Contains(".xdmf"), std::invalid_argument);
  fs::create_directory(dir.path / "taken.xdmf");  // the sidecar's name is a folder
  CHECK_THROWS_WITH_AS(resos::io::check_snapshot_path(dir.path / "taken.h5"), doctest::Contains("taken.xdmf"), std::runtime_error);
  fs::create_directory(dir.path / "folder.h5");
  CHECK_THROWS_WITH_AS(resos::io::check_snapshot_path(dir.path / "folder.h5"), doctest::Contains("folder.h5"), std::runtime_error);
  CHECK(dir.entries() == std::set<std::string>{"folder.h5", "taken.xdmf"});
}

// Each sphere's fraction id, active flag and diameter in an estimate's snapshots, as h5py reads them.
constexpr const char* kFractionReader = R"PY(
import glob, json, os, sys
import h5py
out = {}
for path in sorted(glob.glob(os.path.join(sys.argv[1], "*.h5"))):
    with h5py.File(path, "r") as f:
        t = f["particles/trajectory"]
        out[os.path.basename(path)] = {"fraction": t["fraction"][()].tolist(), "active": t["active"][()].tolist(),
                                       "d": (2 * t["radius"][()]).tolist(), "of": int(f["parameters/fraction"][()])}
print(json.dumps(out))
)PY";

TEST_CASE("snapshot: estimate --snapshots stores each sphere's fraction id, read back by h5py" * doctest::timeout(300)) {
  if (!python_has_h5py()) {
    MESSAGE("skipped: /usr/bin/python3 has no h5py (install python3-h5py)");
    return;
  }
  TempDir dir("fraction_ids");
  const std::string command = std::string(RESOS_BINARY) + " estimate " + quote(fs::path(RESOS_SOURCE_DIR) / "examples" / "lognormal_0.2.toml") +
                              " --n 1500 --fractions 2 --no-skip --seed 2 --threads 1 --accuracy fast --quiet --no-resume --json " +
                              quote(dir.path / "a.json") + " --snapshots " + quote(dir.path / "snap");
  const auto done = resos_test::run(command, dir.path);
  REQUIRE_MESSAGE(done.status == 0, done.err);
  const auto result = resos::io::read_json_file(dir.path / "a.json");
  std::map<int, std::pair<double, double>> range;  // fraction index -> (t_{i-1}, t_i]
  for (const auto& f : result.at("fractions")) range[f.at("fraction").get<int>()] = {f.at("lower").get<double>(), f.at("upper").get<double>()};
  REQUIRE(range.size() == 2);
  write_text(dir.path / "read.py", kFractionReader);
  const auto [status, output] = run("/usr/bin/python3 " + quote(dir.path / "read.py") + " " + quote(dir.path / "snap"));
  REQUIRE_MESSAGE(status == 0, output);
  const auto files = nlohmann::json::parse(output);
  REQUIRE(files.size() == 2);
  for (const auto& [name, f] : files.items()) {
    CAPTURE(name);
    const int own = f.at("of").get<int>();
    CHECK(name == "rep0000_fraction000" + std::to_string(own) + ".h5");
    std::size_t active = 0, boundary = 0;
    for (std::size_t i = 0; i < f.at("d").size(); ++i) {
      const int id = f.at("fraction")[i].get<int>();
      const double d = f.at("d")[i].get<double>();
      REQUIRE(range.count(id) == 1);
      CHECK(d > range[id].first * (1 - 1e-12));  // the sphere lies in its fraction's range
      CHECK(d <= range[id].second * (1 + 1e-12));
      if (f.at("active")[i].get<int>() == 1) {
        CHECK(id == own);  // active spheres are the fraction's own
        ++active;
      } else {
        CHECK(id > own);  // boundary spheres come from the larger fractions
        ++boundary;
      }
    }
    CHECK(active > 0);
    if (own == 2)
      CHECK(boundary == 0);  // the last fraction has no boundary spheres
    else
      CHECK(boundary > 0);
  }
}

TEST_CASE("snapshot: estimate --snapshots checks every file name before the first packing") {
  TempDir dir("snapshot_names");
  fs::create_directories(dir.path / "snap" / "rep0000_fraction0002.xdmf");  // a folder where a sidecar goes
  const std::string command = std::string(RESOS_BINARY) + " estimate " + quote(fs::path(RESOS_SOURCE_DIR) / "examples" / "lognormal_0.2.toml") +
                              " --n 1500 --fractions 2 --no-skip --seed 2 --threads 1 --accuracy fast --quiet --no-resume --json " +
                              quote(dir.path / "a.json") + " --snapshots " + quote(dir.path / "snap");
  const auto done = resos_test::run(command, dir.path);
  CHECK(done.status != 0);
  CHECK(std::count(done.err.begin(), done.err.end(), '\n') == 1);
  CHECK(done.err.find("rep0000_fraction0002.xdmf") != std::string::npos);
  CHECK(!fs::exists(dir.path / "a.json"));
  // Refused before the first packing: fraction 1's snapshot was never written.
  CHECK(!fs::exists(dir.path / "snap" / "rep0000_fraction0001.h5"));
}

TEST_CASE("json_file (test_snapshot.cpp): round trip, pretty format, errors naming the file or key") {
  TempDir dir;
  const fs::path path = dir.path / "result.json";
  const nlohmann::json value = {
      {"packing_density", 0.6385123456789012},
      {"n", 50000},
      {"seed", 18446744073709551615ULL},
      {"tiny", 1e-300},
      {"name", "Mörtel 0/4"},
      {"estimate", {{"mean", 0.716}, {"stderr", 0.0012}}},
      {"fractions", nlohmann::json::array({{{"branch", "controlling"}, {"local_density", 0.62}}, {{"branch", "floating"}}})},
      {"nothing", nullptr}};
  resos::io::write_json_atomically(path, value);
  CHECK(resos::io::read_json_file(path) == value);
  const std::string text = read_text(path);
  CHECK(text.back() == '\n');
  CHECK(text.rfind("{\n  \"estimate\": {\n    \"mean\"", 0) == 0);  // 2-space indent, sorted keys
  CHECK(dir.entries() == std::set<std::string>{"result.json"});

  SUBCASE("a non-finite number is refused, naming its key") {
    nlohmann::json bad = value;
    bad["fractions"][1]["local_density"] = std::numeric_limits<double>::infinity();
    const fs::path other = dir.path / "bad.json";
    try {
      resos::io::write_json_atomically(other, bad);
      FAIL("no exception");
    } catch (const std::invalid_argument& e) {
      const std::string what = e.what();
      CHECK_MESSAGE(what.find(other.string()) != std::string::npos, what);
      CHECK_MESSAGE(what.find("fractions[1].local_density") != std::string::npos, what);
    }
    CHECK(!fs::exists(other));
    try {
      resos::io::write_json_atomically(other, nlohmann::json(std::nan("")));
      FAIL("no exception");
    } catch (const std::invalid_argument& e) {
      CHECK(std::string(e.what()).find("(top level)") != std::string::npos);
    }
    CHECK_THROWS_WITH_AS(resos::io::write_json_atomically(other, nlohmann::json{{"name", "bad \xff utf-8"}}),
                         doctest::Contains(other.string().c_str()), std::runtime_error);
    CHECK(!fs::exists(other));
  }
  SUBCASE("a file that does not exist or is not JSON") {
    const fs::path missing = dir.path / "absent.json";
    CHECK_THROWS_WITH_AS(resos::io::read_json_file(missing), doctest::Contains(missing.string().c_str()), std::runtime_error);
    const fs::path broken = dir.path / "broken.json";
    write_text(broken, "{\n  \"n\": 10,\n  \"phi\": }\n");
    try {
      (void)resos::io::read_json_file(broken);
      FAIL("no exception");
    } catch (const std::runtime_error& e) {
      const std::string what = e.what();
      CHECK_MESSAGE(what.find(broken.string()) != std::string::npos, what);
      CHECK_MESSAGE(what.find("line 3") != std::string::npos, what);
    }
    CHECK_THROWS_WITH_AS(resos::io::read_json_file(dir.path), doctest::Contains("directory"), std::runtime_error);
  }
  SUBCASE("writing into a folder that does not exist") {
    const fs::path nowhere = dir.path / "no" / "result.json";
    CHECK_THROWS_WITH_AS(resos::io::write_json_atomically(nowhere, value), doctest::Contains(nowhere.string().c_str()),
                         std::runtime_error);
    CHECK(!fs::exists(dir.path / "no"));
  }
}
