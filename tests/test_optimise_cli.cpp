// `resos optimise` end to end (docs/optimise.md): a small real run with its JSON, the optimal
// mixture file and the resume directory, and every bad input of the issue: one line naming the
// option, a non-zero exit, no output file.
#include <doctest/doctest.h>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <csignal>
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
  CHECK(j["method"] == "surface");  // the default for two members
  CHECK(j["inputs"]["method"] == "surface");
  CHECK(j["gaussian_process"].is_null());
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
      {"--method kriging", "--method"},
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

namespace {

// Starts `command` through /bin/sh, which execs it (the pid is resos's), with SIGINT at its
// default: a shell's background job would ignore it, and resos leaves an ignored signal ignored.
pid_t start(const std::string& command) {
  const std::string line = "exec " + command;
  const pid_t pid = ::fork();
  if (pid == 0) {
    std::signal(SIGINT, SIG_DFL);
    ::execl("/bin/sh", "sh", "-c", line.c_str(), static_cast<char*>(nullptr));
    ::_exit(127);
  }
  return pid;
}

int evaluation_records(const fs::path& kept) {
  int n = 0;
  std::error_code ec;
  for (const auto& f : fs::directory_iterator(kept / "evaluations", ec)) n += f.path().extension() == ".json" ? 1 : 0;
  return n;
}

}  // namespace

TEST_CASE("optimise_cli: Ctrl-C stops the candidate in flight, keeps what finished, and the same command resumes to the same result" * doctest::timeout(300)) {
  TempDir dir("optimise_interrupt");
  const fs::path mixture = write_pair(dir.path), kept = dir.path / "kept";
  const std::string base = std::string(RESOS_BINARY) + " optimise '" + mixture.string() + "' --n 1500 --repeat 2 --seed 3 --threads 1 --eigen file --quiet --evaluations 4";
  const std::string outputs = " --resume '" + kept.string() + "' --json '" + (dir.path / "r.json").string() + "' --out '" + (dir.path / "best.toml").string() + "'";
  const pid_t pid = start(base + outputs + " > '" + (dir.path / "out.txt").string() + "' 2> '" + (dir.path / "err.txt").string() + "'");
  REQUIRE(pid > 0);
  const auto t0 = std::chrono::steady_clock::now();  // Ctrl-C once the first evaluation is kept (polled for up to 120 s)
  while (evaluation_records(kept) == 0 && std::chrono::steady_clock::now() - t0 < std::chrono::seconds(120)) ::usleep(10000);
  REQUIRE(::kill(pid, SIGINT) == 0);
  int status = 0;
  REQUIRE(::waitpid(pid, &status, 0) == pid);
  REQUIRE(WIFEXITED(status));
  CHECK(WEXITSTATUS(status) == 128 + SIGINT);
  const std::string err = resos_test::read_text(dir.path / "err.txt");
  CHECK(err.find("resos: interrupted: ") != std::string::npos);
  CHECK(err.find("evaluation(s) and ") != std::string::npos);
  CHECK(err.find("kept in " + kept.string()) != std::string::npos);
  CHECK(err.find("run the same command again") != std::string::npos);
  CHECK(std::count(err.begin(), err.end(), '\n') == 1);
  CHECK_FALSE(fs::exists(dir.path / "r.json"));  // nothing under a final name
  CHECK_FALSE(fs::exists(dir.path / "best.toml"));
  const int done = evaluation_records(kept);
  CHECK(done >= 1);
  CHECK(done < 4);

  const resos_test::Run again = run(base + outputs, dir.path);
  REQUIRE_MESSAGE(again.status == 0, again.err);
  const json resumed = json::parse(resos_test::read_text(dir.path / "r.json"));
  const resos_test::Run whole = run(base + " --no-resume --json '" + (dir.path / "whole.json").string() + "'", dir.path);
  REQUIRE_MESSAGE(whole.status == 0, whole.err);
  const json uninterrupted = json::parse(resos_test::read_text(dir.path / "whole.json"));
  REQUIRE(resumed["evaluations"].size() == uninterrupted["evaluations"].size());
  int replayed = 0;
  for (std::size_t e = 0; e < resumed["evaluations"].size(); ++e) {
    CHECK(resumed["evaluations"][e]["shares"] == uninterrupted["evaluations"][e]["shares"]);
    CHECK(resumed["evaluations"][e]["density"] == uninterrupted["evaluations"][e]["density"]);
    replayed += resumed["evaluations"][e]["resumed"].get<bool>() ? 1 : 0;
  }
  CHECK(replayed == done);
  CHECK(resumed["optimum"]["shares"] == uninterrupted["optimum"]["shares"]);
  CHECK(resumed["optimum"]["density"] == uninterrupted["optimum"]["density"]);
  CHECK(fs::exists(dir.path / "best.toml"));
}

#endif
