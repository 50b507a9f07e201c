// The estimate's task farm without MPI (resos/task_farm.hpp, docs/cluster.md): driven by a
// pool of simulated ranks that finish their packings in a shuffled order, it gives
// estimate()'s result bit for bit, for any number of ranks, with and without a resume store.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>
#include <random>
#include <set>

#include "io/estimate_json.hpp"
#include "io/farm_json.hpp"
#include "io/resume_store.hpp"
#include "resos/estimate.hpp"
#include "resos/task_farm.hpp"
#include "test_support.hpp"

using namespace resos;

namespace {

// A power-law number distribution over two decades (p ∝ s^-2): with K/N = 0.5 some fractions
// control, some float (aborted) and some are skipped.
NumberDistribution power_law() {
  std::vector<double> d, w;
  for (int k = 0; k < 16; ++k) {
    d.push_back(std::pow(10.0, k / 8.0));
    w.push_back(std::pow(d.back(), -2.0));
  }
  return make_number_distribution(d, w);
}

Setup power_law_setup() {
  SetupOptions o;
  o.n = 400;
  o.active_share = 0.5;
  return make_setup(power_law(), o);
}

// Deterministic fake engine: C(z) = V_bnd + V_act/φ(z), φ(z) from the sample's mean and largest
// diameter; a target at or below the total density is returned as reached. Its largest density
// tried is the density it stops at, as for a run that climbs monotonically.
kernels::Packing fake_pack(const Setup& setup, std::span<const double> d, const kernels::PackingOptions& o) {
  const FractionSetup* f = nullptr;
  for (const auto* g : setup.nonempty())
    if (g->lower < d.front() && d.front() <= g->upper) f = g;
  REQUIRE(f != nullptr);
  if (o.progress) o.progress({"relax", 0.5, 0.1, 0.0, 1, 0.0});
  double va = 0, vb = 0, sum = 0, dmax = 0;
  for (double x : d) (x <= f->upper ? va : vb) += std::numbers::pi / 6 * x * x * x, sum += x, dmax = std::max(dmax, x);
  const double local = 0.5 + 0.2 * (sum / static_cast<double>(d.size())) / dmax;
  double phi = (va + vb) / (vb + va / local);
  kernels::Packing p;
  if (o.target_density > 0 && o.target_density <= phi) phi = o.target_density, p.reached_target = true;
  p.box_length = std::cbrt((va + vb) / phi);
  p.packing_density = p.peak_density = phi;
  p.steps = static_cast<long>(o.seed % 1000);
  p.device = "fake";
  return p;
}

struct FarmRun {
  EstimateResult result;
  FarmStats stats;
  int packed = 0;  // packings the ranks ran to the end
};

// The farm with `ranks` simulated ranks; each round one packing in flight, drawn by `order`,
// finishes (stops and bounds are honoured as a rank honours them at its progress reports).
FarmRun run_farm(const NumberDistribution& psd, const Setup& setup, const EstimateOptions& options, const EstimateHooks& hooks, int ranks,
                 std::uint64_t order, bool run_ahead = true) {
  EstimateFarm method(psd, setup, options, hooks);
  TaskFarm farm(method, options.repetitions, method.count(), method.initial(), ranks, run_ahead);
  std::mt19937_64 rng(order);
  std::vector<FarmJob> running;
  std::set<std::uint64_t> stopped;
  std::map<std::uint64_t, double> bounds;
  FarmRun run;
  while (!farm.done()) {
    while (static_cast<int>(running.size()) < ranks)
      if (auto job = farm.next_job()) running.push_back(*job);
      else break;
    for (auto id : farm.take_stops()) stopped.insert(id);
    for (auto [id, b] : farm.take_bounds()) bounds[id] = b;
    REQUIRE_FALSE(running.empty());
    const std::size_t k = rng() % running.size();
    const FarmJob job = running[k];
    running.erase(running.begin() + static_cast<std::ptrdiff_t>(k));
    const FarmPacking p = pack_farm_job(psd, setup, options, job, hooks.packer, [&](double phi) {
      return !stopped.count(job.id) && !(bounds.count(job.id) && phi >= bounds[job.id]);
    });
    run.packed += !p.abandoned;
    farm.finished(p);
  }
  run.stats = farm.stats();
  run.result = method.result(run.stats, ranks, 0.0);
  return run;
}

// Every number of the estimate that does not measure time.
void check_same_estimate(const EstimateResult& a, const EstimateResult& b) {
  REQUIRE(a.repetitions.size() == b.repetitions.size());
  CHECK(a.mean == b.mean);
  CHECK((a.standard_error == b.standard_error || (std::isnan(a.standard_error) && std::isnan(b.standard_error))));
  CHECK(a.packed == b.packed);
  CHECK(a.aborted == b.aborted);
  CHECK(a.skipped == b.skipped);
  for (std::size_t r = 0; r < a.repetitions.size(); ++r) {
    CHECK(a.repetitions[r].estimate == b.repetitions[r].estimate);
    REQUIRE(a.repetitions[r].fractions.size() == b.repetitions[r].fractions.size());
    for (std::size_t i = 0; i < a.repetitions[r].fractions.size(); ++i) {
      const FractionOutcome &x = a.repetitions[r].fractions[i], &y = b.repetitions[r].fractions[i];
      CHECK(x.status == y.status);
      CHECK(x.branch == y.branch);
      CHECK(x.container == y.container);
      CHECK(x.threshold == y.threshold);
      CHECK(x.target_density == y.target_density);
      CHECK(x.partial_estimate == y.partial_estimate);
      CHECK((x.container_volume == y.container_volume || (std::isnan(x.container_volume) && std::isnan(y.container_volume))));
      CHECK(x.steps == y.steps);
    }
  }
}

EstimateOptions farm_options(int repetitions) {
  EstimateOptions o;
  o.repetitions = repetitions;
  o.seed = 7;
  return o;
}

}  // namespace

TEST_CASE("task farm: any number of ranks and any finishing order give estimate()'s result bit for bit") {
  const NumberDistribution psd = power_law();
  const Setup setup = power_law_setup();
  EstimateHooks hooks;
  hooks.packer = [&](std::span<const double> d, const kernels::PackingOptions& o) { return fake_pack(setup, d, o); };
  for (const int repetitions : {1, 3}) {
    const EstimateOptions options = farm_options(repetitions);
    const EstimateResult one = estimate(psd, setup, options, hooks);
    REQUIRE(one.aborted > 0);  // the case exercises every status
    REQUIRE(one.skipped > 0);
    REQUIRE(one.packed > 0);
    const int packings = repetitions * static_cast<int>(setup.nonempty().size());
    for (const int ranks : {1, 2, 3, 8, packings + 5})
      for (const std::uint64_t order : {1u, 2u, 3u}) {
        CAPTURE(repetitions);
        CAPTURE(ranks);
        CAPTURE(order);
        const FarmRun run = run_farm(psd, setup, options, hooks, ranks, order);
        check_same_estimate(run.result, one);
        CHECK(run.stats.jobs >= one.packed + one.aborted);  // every packing of the one-process run was made
        CHECK(run.stats.ahead_used <= run.stats.ahead);
        REQUIRE(run.result.farm);
        CHECK(run.result.farm->ranks == ranks);
      }
  }
}

TEST_CASE("task farm: ahead packings are used when their bound matches, and without run-ahead none is started") {
  const NumberDistribution psd = power_law();
  const Setup setup = power_law_setup();
  EstimateHooks hooks;
  hooks.packer = [&](std::span<const double> d, const kernels::PackingOptions& o) { return fake_pack(setup, d, o); };
  const EstimateOptions options = farm_options(2);
  const EstimateResult one = estimate(psd, setup, options, hooks);
  const FarmRun wide = run_farm(psd, setup, options, hooks, 16, 5);
  CHECK(wide.stats.ahead > 0);
  CHECK(wide.stats.ahead_used > 0);  // the first fractions (no target) and exact guesses of floating ones
  const FarmRun plain = run_farm(psd, setup, options, hooks, 16, 5, /*run_ahead=*/false);
  check_same_estimate(plain.result, one);
  CHECK(plain.stats.ahead == 0);
  CHECK(plain.stats.redone == 0);
  CHECK(plain.stats.jobs == one.packed + one.aborted);  // exactly the one-process packings
}

TEST_CASE("task farm: with skip and abort off every packing is independent, and all run at once") {
  const NumberDistribution psd = power_law();
  const Setup setup = power_law_setup();
  EstimateHooks hooks;
  hooks.packer = [&](std::span<const double> d, const kernels::PackingOptions& o) { return fake_pack(setup, d, o); };
  EstimateOptions options = farm_options(2);
  options.skip = false;
  const EstimateResult one = estimate(psd, setup, options, hooks);
  const FarmRun run = run_farm(psd, setup, options, hooks, 100, 9);
  check_same_estimate(run.result, one);
  CHECK(run.stats.redone == 0);  // no target anywhere: every packing ahead is the one-process packing
  CHECK(run.stats.ahead_used == run.stats.ahead);
}

TEST_CASE("task farm: a resume store holds the fresh packings, and a rerun with other ranks packs nothing") {
  const NumberDistribution psd = power_law();
  const Setup setup = power_law_setup();
  EstimateHooks hooks;
  int calls = 0;
  hooks.packer = [&](std::span<const double> d, const kernels::PackingOptions& o) { return ++calls, fake_pack(setup, d, o); };
  const EstimateOptions options = farm_options(2);
  const EstimateResult one = estimate(psd, setup, options, hooks);
  resos_test::TempDir dir("farm_resume");
  const io::ResumeStore store(dir.path / "resume", psd, setup, options);
  EstimateHooks kept = hooks;
  kept.store = &store;
  const FarmRun first = run_farm(psd, setup, options, kept, 4, 11);
  check_same_estimate(first.result, one);
  CHECK(io::resume_record_count(dir.path / "resume") == one.packed + one.aborted);
  calls = 0;
  const FarmRun again = run_farm(psd, setup, options, kept, 7, 12);
  check_same_estimate(again.result, one);
  CHECK(calls == 0);
  CHECK(again.result.resumed == one.packed + one.aborted);
}

TEST_CASE("task farm: a packing is usable for a target only if it ran with it or never met either") {
  FarmPacking p;
  p.job.target_density = 0;
  p.peak_density = 0.60;
  CHECK(usable_for(p, 0.0));
  CHECK(usable_for(p, 0.61));   // the bounded run would never have met 0.61: the same path
  CHECK_FALSE(usable_for(p, 0.60));
  CHECK_FALSE(usable_for(p, 0.55));
  p.job.target_density = 0.58;  // ran with another target it met (peak at it)
  p.peak_density = 0.58;
  CHECK(usable_for(p, 0.58));
  CHECK_FALSE(usable_for(p, 0.59));
  p.peak_density = 0.57;        // it never met its own target either
  CHECK(usable_for(p, 0.59));
  CHECK(usable_for(p, 0.0));
  p.abandoned = true;
  CHECK_FALSE(usable_for(p, 0.58));
}

TEST_CASE("task farm: the messages round-trip exactly through their JSON") {
  FarmPacking p;
  p.job = {42, 3, 5, 0.1 + 0.2, true};
  p.peak_density = std::nextafter(0.6, 1.0);
  p.outcome.fraction = 9;
  p.outcome.status = FractionStatus::aborted;
  p.outcome.box_length = std::cbrt(2.0);
  p.outcome.container_volume = p.outcome.box_length * p.outcome.box_length * p.outcome.box_length;
  p.outcome.packing_density = 1.0 / 3.0;
  p.outcome.max_relative_overlap = 9.87654321e-5;
  p.outcome.steps = 123456;
  p.outcome.device = "cpu";
  p.outcome.warnings = {"d_max/L > 0.25"};
  const FarmPacking q = io::farm_packing_from_json(nlohmann::json::parse(io::to_json(p).dump()));
  CHECK(q.job.id == 42);
  CHECK(q.job.target_density == p.job.target_density);
  CHECK(q.job.ahead);
  CHECK(q.peak_density == p.peak_density);
  CHECK(q.outcome.status == FractionStatus::aborted);
  CHECK(q.outcome.container_volume == p.outcome.container_volume);
  CHECK(q.outcome.packing_density == p.outcome.packing_density);
  CHECK(q.outcome.max_relative_overlap == p.outcome.max_relative_overlap);
  CHECK(q.outcome.warnings == p.outcome.warnings);
}

TEST_CASE("cli: two runs never write the same resume directory at once" * doctest::timeout(120)) {
  resos_test::TempDir dir("farm_lock");
  const auto resume = dir.path / "resume";
  std::filesystem::create_directories(resume);
  const io::FileLock other_run(resume / "lock");
  REQUIRE(other_run.held());
  const auto r = resos_test::run(std::string(RESOS_BINARY) + " estimate " + RESOS_SOURCE_DIR + "/examples/fuller3.toml --n 2000 --fractions 3 --quiet --resume '" +
                                     resume.string() + "'",
                                 dir.path);
  CHECK(r.status == 1);
  CHECK_MESSAGE(r.err.find("another run is writing it") != std::string::npos, r.err);
  CHECK(io::resume_record_count(resume) == 0);
}
