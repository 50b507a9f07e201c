// mpirun -np P resos estimate (docs/cluster.md): the same estimate, bit for bit, as one process
// for Fuller3 and the wide mixture at small N with skipped and aborted fractions; more ranks
// than packings, one rank, one repetition; a killed rank, then a resume with other ranks.
// Registered only when the build has MPI (RESOS_MPI) and mpirun was found.
#ifdef RESOS_MPIRUN
#include <doctest/doctest.h>

#include <signal.h>

#include <chrono>
#include <cmath>
#include <thread>

#include <nlohmann/json.hpp>

#include "io/resume_store.hpp"
#include "test_support.hpp"

namespace fs = std::filesystem;
using nlohmann::json;
using resos_test::run;
using resos_test::TempDir;

namespace {

// Open MPI refuses root unless told; oversubscribe: more ranks than this machine's cores.
std::string mpirun(int ranks) {
  return "OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_mpi_yield_when_idle=1 " + std::string(RESOS_MPIRUN) + " -np " +
         std::to_string(ranks) + " --oversubscribe ";
}

std::string estimate_command(const std::string& mixture, const std::string& options, const fs::path& json_file) {
  return std::string(RESOS_BINARY) + " estimate " + RESOS_SOURCE_DIR + "/examples/" + mixture + " " + options +
         " --accuracy fast --threads 1 --quiet --json '" + json_file.string() + "'";
}

json read_json(const fs::path& p) { return json::parse(resos_test::read_text(p)); }

// The estimate and every fraction's numbers that do not measure time, exactly.
void check_same_estimate(const json& a, const json& b) {
  CHECK(a.at("estimate") == b.at("estimate"));
  CHECK(a.at("counts").at("packed") == b.at("counts").at("packed"));
  CHECK(a.at("counts").at("aborted") == b.at("counts").at("aborted"));
  CHECK(a.at("counts").at("skipped") == b.at("counts").at("skipped"));
  REQUIRE(a.at("fractions").size() == b.at("fractions").size());
  for (std::size_t k = 0; k < a.at("fractions").size(); ++k) {
    json x = a.at("fractions")[k], y = b.at("fractions")[k];
    for (const char* key : {"seconds", "resumed"}) x.erase(key), y.erase(key);
    CAPTURE(k);
    CHECK(x == y);
  }
}

json one_process(const std::string& mixture, const std::string& options, const TempDir& dir) {
  const fs::path file = dir.path / "one.json";
  const auto r = run(estimate_command(mixture, options + " --no-resume", file), dir.path);
  REQUIRE_MESSAGE(r.status == 0, r.err);
  return read_json(file);
}

json farmed(int ranks, const std::string& mixture, const std::string& options, const TempDir& dir) {
  const fs::path file = dir.path / ("np" + std::to_string(ranks) + ".json");
  const auto r = run(mpirun(ranks) + estimate_command(mixture, options, file), dir.path);
  REQUIRE_MESSAGE(r.status == 0, r.err);
  return read_json(file);
}

// The process of `rank` whose command line names `marker` (a test's own folder), or 0.
pid_t rank_process(int rank, const std::string& marker) {
  for (const auto& entry : fs::directory_iterator("/proc")) {
    const std::string name = entry.path().filename().string();
    if (name.find_first_not_of("0123456789") != std::string::npos) continue;
    const std::string cmdline = resos_test::read_text(entry.path() / "cmdline");
    const std::string environ = resos_test::read_text(entry.path() / "environ");
    if (cmdline.find(marker) == std::string::npos || cmdline.rfind(RESOS_BINARY, 0) != 0) continue;
    if (environ.find("OMPI_COMM_WORLD_RANK=" + std::to_string(rank) + '\0') != std::string::npos) return static_cast<pid_t>(std::stoi(name));
  }
  return 0;
}

template <class Predicate>
bool wait_for(Predicate done, std::chrono::seconds limit) {
  const auto until = std::chrono::steady_clock::now() + limit;
  while (!done()) {
    if (std::chrono::steady_clock::now() > until) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return true;
}

}  // namespace

TEST_CASE("mpi: -np 3 gives the one-process estimate bit for bit, skipped and aborted fractions included" * doctest::timeout(600)) {
  TempDir dir("mpi_same");
  int aborted = 0, skipped = 0;
  for (const auto& [mixture, options] : {std::pair{"fuller3.toml", "--n 3000 --fractions 6 --repeat 2 --seed 3"},
                                         std::pair{"concrete_wide.toml", "--n 2000 --repeat 1 --seed 5"}}) {
    CAPTURE(mixture);
    const json one = one_process(mixture, options, dir);
    const json three = farmed(3, mixture, std::string(options) + " --resume '" + (dir.path / mixture).string() + "'", dir);
    check_same_estimate(three, one);
    CHECK_FALSE(one.contains("mpi"));
    REQUIRE(three.contains("mpi"));
    CHECK(three["mpi"]["ranks"] == 3);
    CHECK(three["mpi"]["packings"].get<int>() >= one["counts"]["packed"].get<int>() + one["counts"]["aborted"].get<int>());
    aborted += one["counts"]["aborted"].get<int>(), skipped += one["counts"]["skipped"].get<int>();
    CHECK(resos::io::resume_record_count(dir.path / mixture) == one["counts"]["packed"].get<int>() + one["counts"]["aborted"].get<int>());
  }
  CHECK(aborted > 0);
  CHECK(skipped > 0);
}

TEST_CASE("mpi: more ranks than packings, one rank and one repetition give the one-process estimate" * doctest::timeout(600)) {
  TempDir dir("mpi_ranks");
  const std::string options = "--n 2000 --fractions 3 --repeat 1 --seed 2 --no-resume";
  json one = one_process("fuller3.toml", options, dir);
  const int packings = one["counts"]["packed"].get<int>() + one["counts"]["aborted"].get<int>() + one["counts"]["skipped"].get<int>();
  const json many = farmed(packings + 2, "fuller3.toml", options, dir);
  check_same_estimate(many, one);
  CHECK(many["mpi"]["ranks"] == packings + 2);
  json single = farmed(1, "fuller3.toml", options, dir);  // one rank: exactly today's program
  check_same_estimate(single, one);
  CHECK_FALSE(single.contains("mpi"));
  for (const char* key : {"seconds", "seconds_packing", "seconds_saved", "fractions", "repetitions", "fraction_summary"})
    single.erase(key), one.erase(key);
  CHECK(single == one);
}

TEST_CASE("mpi: a killed rank ends the job naming it, and a rerun with other ranks resumes to the same estimate" * doctest::timeout(600)) {
  TempDir dir("mpi_killed");
  const std::string options = "--n 3000 --fractions 6 --repeat 3 --seed 4";
  const json one = one_process("fuller3.toml", options, dir);
  const fs::path resume = dir.path / "resume";
  const std::string command = mpirun(3) + estimate_command("fuller3.toml", options + " --resume '" + resume.string() + "'", dir.path / "killed.json");
  REQUIRE(std::system(("(" + command + " > '" + (dir.path / "out").string() + "' 2>&1; echo $? > '" + (dir.path / "status").string() + "') &").c_str()) == 0);
  CHECK(wait_for([&] { return resos::io::resume_record_count(resume) >= 1 || fs::exists(dir.path / "status"); }, std::chrono::seconds(300)));
  const pid_t victim = rank_process(1, resume.string());
  REQUIRE(victim > 0);
  REQUIRE(::kill(victim, SIGKILL) == 0);
  REQUIRE(wait_for([&] { return fs::exists(dir.path / "status") && !resos_test::read_text(dir.path / "status").empty(); }, std::chrono::seconds(120)));
  const std::string said = resos_test::read_text(dir.path / "out");
  CHECK(std::stoi(resos_test::read_text(dir.path / "status")) != 0);
  CHECK_MESSAGE(said.find("rank 1") != std::string::npos, said);
  CHECK_FALSE(fs::exists(dir.path / "killed.json"));
  const int kept = resos::io::resume_record_count(resume);
  CHECK(kept >= 1);
  const json again = farmed(2, "fuller3.toml", options + " --resume '" + resume.string() + "'", dir);
  check_same_estimate(again, one);
  CHECK(again["counts"]["resumed"].get<int>() == kept);  // rank 0 keeps a packing only once it is applied in order
}

#endif  // RESOS_MPIRUN
