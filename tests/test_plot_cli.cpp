// `resos plot` refuses bad input before any script runs (docs/cli.md, "plot"): one line naming the
// file or option, a non-zero exit status, no picture. What it draws is tested by
// tests/python/test_plot.py and test_paraview.py, where matplotlib and ParaView are installed.
#include <doctest/doctest.h>

#include <algorithm>
#include <fstream>
#include <set>
#include <string>

#include "tests/test_support.hpp"

namespace fs = std::filesystem;
using resos_test::Run;
using resos_test::TempDir;

namespace {

Run plot(const TempDir& dir, const std::string& args) {
  return resos_test::run(std::string(RESOS_BINARY) + " plot " + args, dir.path);
}

void touch(const fs::path& path) { std::ofstream(path) << "x\n"; }

// One line on stderr that names `what`, a failing status, and the folder as it was.
void refused(const Run& r, const TempDir& dir, const std::string& what, const std::set<std::string>& before) {
  CHECK(r.status != 0);
  CHECK_MESSAGE(std::count(r.err.begin(), r.err.end(), '\n') == 1, r.err);
  CHECK_MESSAGE(r.err.find(what) != std::string::npos, r.err);
  CHECK(dir.entries() == before);
}

}  // namespace

TEST_CASE("plot_cli: bad input is one line naming it, a failing status and no picture") {
  TempDir dir("plot_cli");
  std::string d(1, '\'');  // each argument below is a quoted path in the folder
  d += dir.path.string() + "/";
  touch(dir.path / "snap.h5");
  touch(dir.path / "result.json");
  touch(dir.path / "notes.txt");
  const std::set<std::string> files{"notes.txt", "result.json", "snap.h5"};

  SUBCASE("a file that does not exist") { refused(plot(dir, d + "missing.h5'"), dir, "missing.h5", files); }
  SUBCASE("an unknown extension") { refused(plot(dir, d + "notes.txt'"), dir, "notes.txt", files); }
  SUBCASE("a picture format the scripts do not write") { refused(plot(dir, d + "snap.h5' -o " + d + "snap.pdf'"), dir, "snap.pdf", files); }
  SUBCASE("--render writes PNG only") { refused(plot(dir, d + "snap.h5' --render -o " + d + "snap.svg'"), dir, "--render", files); }
  SUBCASE("bad option values") {
    refused(plot(dir, d + "snap.h5' --axis w"), dir, "--axis", files);
    refused(plot(dir, d + "snap.h5' --position 1.5"), dir, "--position", files);
    refused(plot(dir, d + "snap.h5' --colour size"), dir, "--colour", files);
    refused(plot(dir, d + "snap.h5' --bogus"), dir, "--bogus", files);
  }
  SUBCASE("cut options with --render or with a result") {
    refused(plot(dir, d + "snap.h5' --render --axis x"), dir, "--axis", files);
    refused(plot(dir, d + "result.json' --position 0.2"), dir, "result.json", files);
  }
  SUBCASE("an output that is a folder") {
    fs::create_directory(dir.path / "snap.png");
    refused(plot(dir, d + "snap.h5'"), dir, "snap.png", {"notes.txt", "result.json", "snap.h5", "snap.png"});
    CHECK(fs::is_directory(dir.path / "snap.png"));
  }
}
