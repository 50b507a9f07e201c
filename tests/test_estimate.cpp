// The estimate driver (docs/method.md §4–§6): skip/abort agree with packing everything, resume
// after an interruption gives the identical estimate, the JSON recomputes the estimate. A fake engine
// whose container volume is a deterministic function of the sample keeps these fast; the real
// engine runs once at small N.
#include <doctest/doctest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <sys/wait.h>
#include <numbers>
#include <numeric>
#include <stdexcept>
#include <mutex>
#include <thread>

#include <nlohmann/json.hpp>

#include "io/estimate_json.hpp"
#include "io/resume_store.hpp"
#include "resos/estimate.hpp"

#include <unistd.h>

namespace fs = std::filesystem;
using namespace resos;
using nlohmann::json;
using resos::io::resume_record_count;
using resos::io::resume_record_path;
using resos::io::to_json;

namespace {

// A power-law number distribution over two decades (p ∝ s^-2): with K/N = 0.5 some fractions
// control, some float (aborted) and some are skipped.
NumberDistribution power_law() {
  std::vector<double> d, w;
  for (int k = 0; k < 16; ++k) {
    d.push_back(std::pow(10.0, k / 8.0));  // 1 … 75
    w.push_back(std::pow(d.back(), -2.0));
  }
  return make_number_distribution(d, w);
}

// Deterministic fake engine: the active spheres (≤ t_i of the fraction the sample belongs to)
// fill the space beside the boundary spheres at local density φ(z) = 0.5 + 0.2·(mean d / max d),
// C(z) = V_bnd + V_act/φ(z); the early stop of kernels::pack is mimicked: a target density below
// the total density is returned as reached.
struct FakeEngine {
  const Setup* setup = nullptr;
  int calls = 0;
  int fail_after = -1;  // throw on call number fail_after + 1
  double local_base = 0.5, local_slope = 0.2;  // φ(z) = base + slope·(mean d / max d)
  double first_local = 0;                       // > 0: the first fraction's φ instead
  std::atomic<bool>* stop = nullptr;            // raised during call number stop_on_call (a Ctrl-C)
  int stop_on_call = -1;
  kernels::Packing operator()(std::span<const double> d, const kernels::PackingOptions& o) {
    if (fail_after >= 0 && calls >= fail_after) throw std::runtime_error("fake engine: interrupted");
    ++calls;
    if (stop && calls == stop_on_call) stop->store(true);
    if (o.progress) o.progress({"relax", 0.5, 0.1, 0.0, 1, 0.0});  // as the engine reports a few times a second
    const FractionSetup* f = nullptr;
    for (const auto* g : setup->nonempty())
      if (g->lower < d.front() && d.front() <= g->upper) f = g;
    REQUIRE(f != nullptr);
    double va = 0, vb = 0, sum = 0, dmax = 0;
    for (double x : d) (x <= f->upper ? va : vb) += std::numbers::pi / 6 * x * x * x, sum += x, dmax = std::max(dmax, x);
    const double local = first_local > 0 && f == setup->nonempty().front()
                             ? first_local
                             : local_base + local_slope * (sum / static_cast<double>(d.size())) / dmax;
    double phi = (va + vb) / (vb + va / local);
    kernels::Packing p;
    if (o.target_density > 0 && o.target_density <= phi) {
      phi = o.target_density;
      p.reached_target = true;
    }
    p.box_length = std::cbrt((va + vb) / phi);
    p.packing_density = phi;
    p.steps = static_cast<long>(o.seed % 1000);
    p.device = "fake";
    return p;
  }
};

// Polls `done` every millisecond until it holds or `limit` has passed (a broken implementation
// fails its checks instead of hanging the test).
template <class Predicate>
void wait_until(Predicate done, std::chrono::steady_clock::duration limit) {
  const auto until = std::chrono::steady_clock::now() + limit;
  while (!done() && std::chrono::steady_clock::now() < until) std::this_thread::sleep_for(std::chrono::milliseconds(1));
}

EstimateHooks hooks_of(FakeEngine& e) {
  EstimateHooks h;
  h.packer = [&e](std::span<const double> d, const kernels::PackingOptions& o) { return e(d, o); };
  return h;
}

// The same for side-by-side repetitions: one packing at a time inside the fake engine.
EstimateHooks locked_hooks_of(FakeEngine& e, std::mutex& m) {
  EstimateHooks h;
  h.packer = [&e, &m](std::span<const double> d, const kernels::PackingOptions& o) {
    const std::lock_guard lock(m);
    return e(d, o);
  };
  return h;
}

Setup power_law_setup(std::size_t n) {
  SetupOptions o;
  o.n = n;
  o.active_share = 0.5;
  return make_setup(power_law(), o);
}

FakeEngine engine_for(const Setup& s) {
  FakeEngine e;
  e.setup = &s;
  return e;
}

// hooks with a resume directory as their store (the store outlives the call).
EstimateHooks kept_in(EstimateHooks h, const io::ResumeStore& store) {
  h.store = &store;
  return h;
}

fs::path fresh_dir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("resos_test_estimate_" + std::to_string(::getpid()) + "_" + name);
  fs::remove_all(dir);
  return dir;
}

// The estimate recomputed from the JSON alone, with its own arithmetic.
std::vector<double> recompute(const json& j) {
  std::vector<double> out;
  int rep = -1;
  double c = 0, v = 0;
  bool first = true;
  for (const auto& f : j.at("fractions")) {
    if (f.at("repetition").get<int>() != rep) {
      if (rep >= 0) out.push_back(v / c);
      rep = f.at("repetition").get<int>();
      c = v = 0;
      first = true;
    }
    const double w = f.at("p").get<double>() / f.at("active").get<double>();
    const double vi = w * f.at("v_active").get<double>();
    const double a = c + vi;
    const std::string status = f.at("status");
    if (status == "packed") {
      const double cp = w * (f.at("container_volume").get<double>() - f.at("v_boundary").get<double>());
      c = first ? cp : std::max(cp, a);
    } else {
      c = a;
    }
    v += vi;
    first = false;
  }
  out.push_back(v / c);
  return out;
}

}  // namespace

TEST_CASE("estimate: skip and abort give the same estimate as packing everything") {
  const auto psd = power_law();
  const Setup setup = power_law_setup(400);
  REQUIRE(setup.effective >= 6);
  EstimateOptions o;
  o.repetitions = 3;
  o.seed = 11;

  FakeEngine full_engine = engine_for(setup);
  o.skip = false;
  const EstimateResult full = estimate(psd, setup, o, hooks_of(full_engine));
  CHECK(full.skipped == 0);
  CHECK(full.aborted == 0);
  CHECK(full.packed == 3 * setup.effective);
  double min_local = 1;
  for (const auto& rep : full.repetitions)
    for (const auto& f : rep.fractions) min_local = std::min(min_local, f.local_density);
  REQUIRE(min_local >= default_skip_bound);  // the skip rule's premise holds for this engine

  FakeEngine fast_engine = engine_for(setup);
  o.skip = true;
  const EstimateResult fast = estimate(psd, setup, o, hooks_of(fast_engine));
  CHECK(fast.skipped > 0);
  CHECK(fast.aborted > 0);
  CHECK(fast_engine.calls < full_engine.calls);
  CHECK(fast.packed + fast.aborted + fast.skipped == 3 * setup.effective);
  REQUIRE(fast.repetitions.size() == 3);
  for (std::size_t r = 0; r < 3; ++r) {
    CHECK(fast.repetitions[r].estimate == doctest::Approx(full.repetitions[r].estimate).epsilon(1e-12));
    for (std::size_t i = 0; i < fast.repetitions[r].fractions.size(); ++i) {
      const auto& a = fast.repetitions[r].fractions[i];
      const auto& b = full.repetitions[r].fractions[i];
      CHECK(a.container == doctest::Approx(b.container).epsilon(1e-12));
      if (a.status != FractionStatus::packed) CHECK(b.branch == Branch::floating);
    }
  }
  CHECK(fast.mean == doctest::Approx(full.mean).epsilon(1e-12));
  CHECK(fast.standard_error == doctest::Approx(full.standard_error).epsilon(1e-9));
  CHECK(full.standard_error > 0);
  CHECK(full.mean > 0.4);
  CHECK(full.mean < 1.0);
}

TEST_CASE("estimate: fractions far looser than the skip bound lower it, and skipping stays exact") {
  // Fines among a coarse window pack at local densities of a few percent (the wide mixture's
  // first fraction: 0.02–0.04, all its fractions below 0.45); the skip rule assumes φ_i ≥ b.
  // Here the first fraction packs at 0.03 and the others at 0.1, all below b = 0.4: the
  // estimate with skip and abort must still equal packing everything, and say b was lowered.
  // (On this fake PSD the coarse fractions float either way; the wide mixture is where a fixed
  // b = 0.4 went wrong: 0.980 against 0.910 without skipping, bench/README.md.)
  const Setup setup = power_law_setup(400);
  auto run = [&](bool skip) {
    FakeEngine e = engine_for(setup);
    e.first_local = 0.03;
    e.local_base = 0.1;
    e.local_slope = 0.0;
    EstimateOptions o;
    o.repetitions = 2;
    o.seed = 5;
    o.skip = skip;
    return estimate(power_law(), setup, o, hooks_of(e));
  };
  const EstimateResult full = run(false);
  const EstimateResult fast = run(true);
  CHECK(fast.mean == doctest::Approx(full.mean).epsilon(1e-12));
  for (std::size_t r = 0; r < 2; ++r)
    CHECK(fast.repetitions[r].estimate == doctest::Approx(full.repetitions[r].estimate).epsilon(1e-12));
  REQUIRE_FALSE(fast.notes.empty());
  CHECK(fast.notes.front().find("lowered") != std::string::npos);
}

TEST_CASE("estimate: statistics over repetitions and reproducibility") {
  const auto psd = power_law();
  const Setup setup = power_law_setup(300);
  EstimateOptions o;
  o.repetitions = 4;
  o.seed = 3;
  FakeEngine e1 = engine_for(setup), e2 = engine_for(setup);
  const EstimateResult a = estimate(psd, setup, o, hooks_of(e1));
  const EstimateResult b = estimate(psd, setup, o, hooks_of(e2));
  CHECK(a.mean == b.mean);
  std::vector<double> x;
  for (const auto& rep : a.repetitions) x.push_back(rep.estimate);
  const double mean = std::accumulate(x.begin(), x.end(), 0.0) / 4;
  double ss = 0;
  for (double v : x) ss += (v - mean) * (v - mean);
  CHECK(a.mean == doctest::Approx(mean));
  CHECK(a.standard_error == doctest::Approx(std::sqrt(ss / 3) / 2));
  REQUIRE(a.fractions.size() == static_cast<std::size_t>(setup.effective));
  CHECK(a.fractions.back().partial_estimate_mean == doctest::Approx(a.mean));
  // a different seed draws other samples
  o.seed = 4;
  FakeEngine e3 = engine_for(setup);
  CHECK(estimate(psd, setup, o, hooks_of(e3)).mean != a.mean);
}

TEST_CASE("estimate: resume after an interruption gives the identical estimate") {
  const auto psd = power_law();
  const Setup setup = power_law_setup(300);
  EstimateOptions o;
  o.repetitions = 2;
  o.seed = 5;
  FakeEngine reference_engine = engine_for(setup);
  const EstimateResult reference = estimate(psd, setup, o, hooks_of(reference_engine));
  const int total = reference_engine.calls;
  REQUIRE(total >= 4);

  const fs::path dir = fresh_dir("resume");
  FakeEngine broken = engine_for(setup);
  broken.fail_after = total / 2;
  {
    const io::ResumeStore store(dir, psd, setup, o);
    CHECK_THROWS_WITH_AS((void)estimate(psd, setup, o, kept_in(hooks_of(broken), store)), "fake engine: interrupted", std::runtime_error);
  }
  CHECK(fs::exists(dir / "inputs.json"));
  CHECK(fs::exists(resume_record_path(dir, 0, setup.nonempty().front()->index)));

  FakeEngine rest = engine_for(setup);
  const io::ResumeStore store(dir, psd, setup, o);
  const EstimateResult resumed = estimate(psd, setup, o, kept_in(hooks_of(rest), store));
  CHECK(rest.calls == total - total / 2);  // only what was missing
  CHECK(resumed.resumed == total / 2);
  CHECK(resumed.mean == reference.mean);  // identical, not just close
  CHECK(resumed.resume_dir == dir.string());
  for (std::size_t r = 0; r < 2; ++r) CHECK(resumed.repetitions[r].estimate == reference.repetitions[r].estimate);

  // a third run redoes nothing
  FakeEngine none = engine_for(setup);
  CHECK(estimate(psd, setup, o, kept_in(hooks_of(none), store)).mean == reference.mean);
  CHECK(none.calls == 0);

  // other inputs in the same directory are refused
  EstimateOptions other = o;
  other.seed = 6;
  CHECK_THROWS_WITH_AS(io::ResumeStore(dir, psd, setup, other), doctest::Contains("they differ in 'seed'"), std::runtime_error);
  other = o;
  other.skip = false;
  CHECK_THROWS_AS(io::ResumeStore(dir, psd, setup, other), std::runtime_error);
  other = o;
  other.packing.max_kicks = 4;  // part of the protocol: a directory made with other kicks is refused
  CHECK_THROWS_WITH_AS(io::ResumeStore(dir, psd, setup, other), doctest::Contains("they differ in 'packing'"), std::runtime_error);
  // a record of other inputs among the kept ones is refused, naming it
  const fs::path record = resume_record_path(dir, 0, setup.nonempty().front()->index);
  json r = json::parse(std::ifstream(record));
  r["fingerprint"] = "0000000000000000";
  std::ofstream(record) << r.dump();
  FakeEngine e = engine_for(setup);
  const std::string refusal = record.string() + " belongs to a different mixture";
  CHECK_THROWS_WITH_AS((void)estimate(psd, setup, o, kept_in(hooks_of(e), store)), doctest::Contains(refusal.c_str()), std::runtime_error);
  CHECK(e.calls == 0);
  fs::remove_all(dir);
}

TEST_CASE("estimate: run_fraction on plain values gives each fraction of the whole estimate") {
  const auto psd = power_law();
  const Setup setup = power_law_setup(300);
  EstimateOptions o;
  o.repetitions = 2;
  o.seed = 9;
  FakeEngine whole = engine_for(setup);
  const EstimateResult reference = estimate(psd, setup, o, hooks_of(whole));
  // Each fraction alone, from what the ones before it handed on: C_{1..i−1}, ΣV and the bound b.
  FakeEngine single = engine_for(setup);
  const EstimateHooks hooks = hooks_of(single);
  const FractionRunner runner(psd, o, hooks);
  const auto fractions = setup.nonempty();
  for (const auto& rep : reference.repetitions) {
    FractionTask task;
    task.seed = o.seed, task.repetition = rep.repetition, task.count = static_cast<int>(fractions.size());
    task.skip_bound = o.skip_bound;
    for (std::size_t k = 0; k < fractions.size(); ++k) {
      const FractionOutcome& expected = rep.fractions[k];
      task.fraction = *fractions[k];
      task.position = static_cast<int>(k) + 1;
      const FractionOutcome o1 = runner.run_fraction(task);
      CHECK(o1.status == expected.status);
      CHECK(o1.branch == expected.branch);
      CHECK(o1.container == expected.container);
      CHECK(o1.partial_estimate == expected.partial_estimate);
      CHECK(o1.target_density == expected.target_density);
      task.container_before = expected.container;
      task.volume_before += expected.volume;
      if (expected.status == FractionStatus::packed) task.skip_bound = std::min(task.skip_bound, expected.local_density);
    }
  }
  CHECK(single.calls == whole.calls);
}

TEST_CASE("estimate: a resume directory of an older protocol block (no max_kicks) is refused, not mixed") {
  const auto psd = power_law();
  const Setup setup = power_law_setup(300);
  EstimateOptions o;
  const fs::path dir = fresh_dir("old_inputs");
  { const io::ResumeStore made(dir, psd, setup, o); }
  json inputs = json::parse(std::ifstream(dir / "inputs.json"));
  inputs["packing"].erase("max_kicks");  // as written before max_kicks was part of the fingerprint
  std::ofstream(dir / "inputs.json") << inputs.dump(1);
  CHECK_THROWS_WITH_AS(io::ResumeStore(dir, psd, setup, o),
                       doctest::Contains("holds results of a different mixture or options (they differ in 'packing')"), std::runtime_error);
  fs::remove_all(dir);
}

TEST_CASE("estimate: a raised stop flag interrupts the run, keeping the finished packings for a resume") {
  const auto psd = power_law();
  const Setup setup = power_law_setup(300);
  for (const int jobs : {1, 2}) {
    CAPTURE(jobs);
    EstimateOptions o;
    o.repetitions = 2;
    o.seed = 5;
    o.jobs = jobs;
    o.packing.threads = 1;
    std::mutex engine_mutex;  // jobs = 2: packings one at a time, so which one is lost is known
    FakeEngine reference_engine = engine_for(setup);
    const EstimateResult reference = estimate(psd, setup, o, locked_hooks_of(reference_engine, engine_mutex));
    const int total = reference_engine.calls;
    REQUIRE(total >= 4);

    std::atomic<bool> stop{false};
    o.stop = &stop;
    const fs::path dir = fresh_dir("stop" + std::to_string(jobs));
    const io::ResumeStore store(dir, psd, setup, o);
    FakeEngine interrupted = engine_for(setup);
    interrupted.stop = &stop;
    interrupted.stop_on_call = 2;  // the flag goes up during the second packing, which is lost
    CHECK_THROWS_AS((void)estimate(psd, setup, o, kept_in(locked_hooks_of(interrupted, engine_mutex), store)), EstimateInterrupted);
    CHECK(resume_record_count(dir) == 1);
    std::ofstream(dir / "rep0000_fraction0002.json.tmp1234") << "{";  // a record being written
    std::ofstream(dir / "lock");
    CHECK(resume_record_count(dir) == 1);  // counts records only
    fs::remove(dir / "rep0000_fraction0002.json.tmp1234");
    CHECK(interrupted.calls <= 3);  // at most the other job's packing in flight began after the flag

    stop = false;
    FakeEngine rest = engine_for(setup);
    const EstimateResult resumed = estimate(psd, setup, o, kept_in(locked_hooks_of(rest, engine_mutex), store));
    CHECK(rest.calls == total - 1);
    CHECK(resumed.resumed == 1);
    CHECK(resumed.mean == reference.mean);
    fs::remove_all(dir);
  }
}

TEST_CASE("estimate: repetitions side by side give the identical estimate, hooks one at a time") {
  const auto psd = power_law();
  const Setup setup = power_law_setup(300);
  EstimateOptions o;
  o.repetitions = 4;
  o.seed = 7;
  o.packing.threads = 1;
  FakeEngine reference_engine = engine_for(setup);
  const EstimateResult reference = estimate(psd, setup, o, hooks_of(reference_engine));

  // The fake engine behind a lock; the first two packings wait (up to 10 s) until both are in
  // flight, so side-by-side packing is observed, not assumed.
  FakeEngine engine = engine_for(setup);
  std::mutex engine_mutex;
  std::atomic<int> in_flight{0}, most_in_flight{0}, started{0};
  std::atomic<bool> hook_inside{false}, hooks_overlapped{false};
  std::atomic<int> fraction_events{0}, repetition_events{0}, snapshots{0};
  EstimateHooks h;
  h.packer = [&](std::span<const double> d, const kernels::PackingOptions& k) {
    const int now = ++in_flight;
    for (int seen = most_in_flight; now > seen && !most_in_flight.compare_exchange_weak(seen, now);) {}
    if (started++ < 2) wait_until([&] { return most_in_flight >= 2; }, std::chrono::seconds(10));
    kernels::Packing p;
    {
      const std::lock_guard lock(engine_mutex);
      p = engine(d, k);
    }
    --in_flight;
    return p;
  };
  auto enter = [&] {
    if (hook_inside.exchange(true)) hooks_overlapped = true;
  };
  h.on_event = [&](const EstimateEvent& e) {
    enter();
    if (e.kind == EstimateEventKind::fraction_finished) ++fraction_events;
    if (e.kind == EstimateEventKind::repetition_finished) ++repetition_events;
    hook_inside = false;
  };
  h.on_packing = [&](const FractionPacking&) {
    enter();
    ++snapshots;
    hook_inside = false;
  };
  o.jobs = 2;
  const EstimateResult side = estimate(psd, setup, o, h);
  CHECK(most_in_flight == 2);  // two repetitions packed at once, never more than --jobs
  CHECK_FALSE(hooks_overlapped.load());
  CHECK(engine.calls == reference_engine.calls);
  CHECK(snapshots == engine.calls);
  CHECK(repetition_events == 4);
  CHECK(fraction_events == 4 * setup.effective);
  CHECK(side.mean == reference.mean);
  CHECK(side.standard_error == reference.standard_error);
  REQUIRE(side.repetitions.size() == 4);
  for (std::size_t r = 0; r < 4; ++r) {
    CHECK(side.repetitions[r].repetition == static_cast<int>(r));
    CHECK(side.repetitions[r].estimate == reference.repetitions[r].estimate);
    REQUIRE(side.repetitions[r].fractions.size() == reference.repetitions[r].fractions.size());
    for (std::size_t k = 0; k < side.repetitions[r].fractions.size(); ++k) {
      CHECK(side.repetitions[r].fractions[k].status == reference.repetitions[r].fractions[k].status);
      CHECK(side.repetitions[r].fractions[k].container == reference.repetitions[r].fractions[k].container);
    }
  }
  CHECK(to_json(side).at("jobs").get<int>() == 2);

  // Bad options.
  o.jobs = 0;
  CHECK_THROWS_AS((void)estimate(psd, setup, o, hooks_of(reference_engine)), std::invalid_argument);
  o.jobs = 2;
  o.packing.threads = 0;  // a worker thread has no OpenMP default to share out
  CHECK_THROWS_AS((void)estimate(psd, setup, o, hooks_of(reference_engine)), std::invalid_argument);
}

TEST_CASE("estimate: an error in one side-by-side repetition stops the others and is rethrown") {
  const auto psd = power_law();
  const Setup setup = power_law_setup(300);
  EstimateOptions o;
  o.repetitions = 2;
  o.seed = 7;
  o.packing.threads = 1;
  o.jobs = 2;
  const fs::path dir = fresh_dir("jobs_error");
  const io::ResumeStore store(dir, psd, setup, o);
  std::atomic<int> calls{0};
  std::atomic<bool> stopped_by_progress{false};
  EstimateHooks h;
  // Repetition 0 fails at once; repetition 1's packing runs "forever" (reporting progress) until
  // it is stopped.
  h.packer = [&](std::span<const double>, const kernels::PackingOptions& k) -> kernels::Packing {
    ++calls;
    if (k.seed == packing_seed(o.seed, 0, setup.nonempty().front()->index)) {
      wait_until([&] { return calls >= 2; }, std::chrono::seconds(10));
      throw std::runtime_error("fake engine: failed");  // once the other repetition's packing runs
    }
    const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(20);
    while (std::chrono::steady_clock::now() < until) {
      REQUIRE(k.progress);
      try {
        k.progress(kernels::PackingProgress{"compress", 0.5, 0.01, 0, 1, 0.1});
      } catch (...) {
        stopped_by_progress = true;
        throw;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    throw std::runtime_error("fake engine: never stopped");
  };
  const auto t0 = std::chrono::steady_clock::now();
  CHECK_THROWS_WITH_AS((void)estimate(psd, setup, o, kept_in(h, store)), "fake engine: failed", std::runtime_error);
  CHECK(std::chrono::steady_clock::now() - t0 < std::chrono::seconds(15));
  CHECK(calls == 2);
  CHECK(stopped_by_progress.load());
  fs::remove_all(dir);
}

TEST_CASE("estimate: a note says when the estimate rests on a fraction whose window leaves coarser classes out") {
  const auto psd = power_law();
  auto note_on = [&](const EstimateResult& r) {
    for (const auto& n : r.notes)
      if (n.find("the estimate rests on fraction") != std::string::npos) return n;
    return std::string{};
  };
  auto resting = [](const EstimateResult& r) {
    int last = 0;
    for (const auto& o : r.repetitions[0].fractions)
      if (o.branch == Branch::controlling) last = o.fraction;
    return last;
  };
  SetupOptions so;
  so.n = 300;
  so.active_share = 0.5;
  so.dmax_over_l_limit = 0.1;  // narrow windows: every fraction's sample stops short of T
  const Setup narrow = make_setup(psd, so);
  // Fraction 1 packs loosely, every other one densely: they float, and Φ̂ rests on fraction 1.
  FakeEngine e1 = engine_for(narrow);
  e1.first_local = 0.2, e1.local_base = 0.9, e1.local_slope = 0;
  EstimateOptions o;
  o.seed = 3;
  const EstimateResult a = estimate(psd, narrow, o, hooks_of(e1));
  const int j = resting(a);
  REQUIRE(j == narrow.nonempty().front()->index);
  const FractionSetup& f = narrow.fraction[static_cast<std::size_t>(j - 1)];
  REQUIRE(f.d_max < narrow.largest);
  const std::string note = note_on(a);
  CHECK(note.find("fraction " + std::to_string(j) + " ") != std::string::npos);
  CHECK(note.find("1 of 1 repetitions") != std::string::npos);

  // Windows up to T (the original study): nothing is left out, no note.
  so.boundary_ratio = std::numeric_limits<double>::infinity();
  const Setup full = make_setup(psd, so);
  FakeEngine e2 = engine_for(full);
  e2.first_local = 0.2, e2.local_base = 0.9, e2.local_slope = 0;
  const EstimateResult b = estimate(psd, full, o, hooks_of(e2));
  for (const auto& g : full.nonempty()) CHECK(g->d_max == full.largest);
  CHECK(resting(b) == full.nonempty().front()->index);
  CHECK(note_on(b).empty());
}

TEST_CASE("estimate: the JSON recomputes the estimate") {
  const auto psd = power_law();
  const Setup setup = power_law_setup(300);
  EstimateOptions o;
  o.repetitions = 2;
  FakeEngine e = engine_for(setup);
  const EstimateResult r = estimate(psd, setup, o, hooks_of(e));
  const json j = json::parse(to_json(r).dump());  // through text, as a reader sees it
  CHECK(j.at("estimate").at("mean").get<double>() == r.mean);
  CHECK(j.at("estimate").at("stderr").is_number());
  CHECK(j.at("fractions_effective").get<int>() == setup.effective);
  CHECK(j.at("fractions").size() == 2u * static_cast<std::size_t>(setup.effective));
  for (const auto& f : j.at("fractions"))
    for (const char* key : {"d_min", "d_max", "p", "active", "boundary", "v_active", "v_boundary", "container_volume", "local_density", "branch",
                            "status", "seconds"})
      CHECK(f.contains(key));
  const auto recomputed = recompute(j);
  REQUIRE(recomputed.size() == 2);
  for (std::size_t k = 0; k < 2; ++k) CHECK(recomputed[k] == doctest::Approx(r.repetitions[k].estimate).epsilon(1e-14));
  CHECK((recomputed[0] + recomputed[1]) / 2 == doctest::Approx(j.at("estimate").at("mean").get<double>()).epsilon(1e-14));

  // one repetition: no standard error
  o.repetitions = 1;
  const json one = to_json(estimate(psd, setup, o, hooks_of(e)));
  CHECK(one.at("estimate").at("stderr").is_null());
}

TEST_CASE("estimate: no boundary spheres pack the active ones only") {
  const auto psd = power_law();
  SetupOptions so;
  so.n = 300;
  so.active_share = 0.5;
  so.no_boundary = true;
  const Setup setup = make_setup(psd, so);
  EstimateOptions o;
  FakeEngine e = engine_for(setup);
  const EstimateResult r = estimate(psd, setup, o, hooks_of(e));
  for (const auto& f : r.repetitions[0].fractions) {
    CHECK(f.boundary == 0);
    CHECK(f.v_boundary == 0.0);
    CHECK(f.active == 300);
  }
}

TEST_CASE("estimate: the real engine, skip and abort against packing everything" * doctest::timeout(300)) {
  // Small N: a handful of fractions of a two-decade PSD.
  const auto psd = make_number_distribution({1.0, 1.6, 2.5, 4.0}, {0.9, 0.08, 0.015, 0.005});
  SetupOptions so;
  so.n = 300;
  so.fractions = 3;
  so.active_share = 0.5;
  const Setup setup = make_setup(psd, so);
  REQUIRE(setup.effective >= 2);
  EstimateOptions o;
  o.seed = 2;
  o.packing.density_tolerance = 1e-3;
  o.packing.threads = 1;
  o.skip = false;
  EstimateResult full;
  try {
    full = estimate(psd, setup, o);
  } catch (const std::exception& ex) {
    FAIL_CHECK("the packing engine failed: " << std::string(ex.what()));
    return;
  }
  o.skip = true;
  const EstimateResult fast = estimate(psd, setup, o);
  MESSAGE("real engine: no-skip " << full.mean << " in " << full.seconds << " s; skip/abort " << fast.mean << " in " << fast.seconds
                                  << " s (aborted " << fast.aborted << ", skipped " << fast.skipped << ")");
  CHECK(full.mean > 0.6);
  CHECK(full.mean < 0.8);
  for (const auto& f : full.repetitions[0].fractions) CHECK(f.max_relative_overlap <= 1e-4 * (1 + 1e-9));
  // An aborted compression follows another path to its stop than a full one: the estimates
  // agree to the engine's density tolerance, not bit for bit.
  CHECK(fast.mean == doctest::Approx(full.mean).epsilon(5e-3));
}

#ifdef RESOS_BINARY
namespace {

// Runs a shell command, returns its exit status; stdout and stderr go to `output`.
int run(const std::string& command, std::string& output) {
  // One log per process: ctest runs the test cases in parallel processes.
  const fs::path log = fs::temp_directory_path() / ("resos_test_estimate_cli." + std::to_string(::getpid()) + ".log");
  const int status = std::system((command + " > " + log.string() + " 2>&1").c_str());
  std::ifstream in(log);
  output.assign(std::istreambuf_iterator<char>(in), {});
  in.close();
  fs::remove(log);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

json read_json(const fs::path& p) {
  std::ifstream in(p);
  return json::parse(in);
}

}  // namespace

TEST_CASE("cli: with no m, K/N or β given, a single sample that cannot fit the box becomes more fractions") {
  // Fuller3 at N = 20 000: N·p(τ) = 1.8 ≥ β = 1 picks m = 1 (docs/method.md §1), a sample with the
  // 10 mm beads at d_max/L = 0.56. The default setup then takes more fractions at K/N = 0.5.
  const fs::path dir = fresh_dir("cli_single");
  fs::create_directories(dir);
  const std::string bin = RESOS_BINARY;
  const std::string mix = std::string(RESOS_SOURCE_DIR) + "/examples/fuller3.toml";
  std::string out;
  REQUIRE(run(bin + " setup " + mix + " --n 20000 --json " + (dir / "setup.json").string(), out) == 0);
  CHECK(out.find("took m = 2") != std::string::npos);
  const json s = read_json(dir / "setup.json").at("setup");
  CHECK(s.at("fractions_effective").get<int>() >= 2);
  for (const auto& f : s.at("fraction"))
    if (!f.at("empty").get<bool>()) CHECK(f.at("expected_dmax_over_l").get<double>() <= 0.4 + 1e-12);
  // Given explicitly, m = 1 stays m = 1 (and says the sample is over the limit).
  REQUIRE(run(bin + " setup " + mix + " --n 20000 --fractions 1", out) == 0);
  CHECK(out.find("above the limit") != std::string::npos);
  fs::remove_all(dir);
}

TEST_CASE("cli: resos setup prints and writes the fractions, bad options fail with one line") {
  const fs::path dir = fresh_dir("cli_setup");
  fs::create_directories(dir);
  const std::string bin = RESOS_BINARY;
  const std::string mix = std::string(RESOS_SOURCE_DIR) + "/examples/concrete_wide.toml";
  std::string out;
  REQUIRE(run(bin + " setup " + mix + " --json " + (dir / "setup.json").string(), out) == 0);
  CHECK(out.find("effective m") != std::string::npos);
  const json j = read_json(dir / "setup.json");
  const json& s = j.at("setup");
  CHECK(s.at("n").get<int>() == 50000);
  CHECK(s.at("fractions_effective").get<int>() >= 25);  // the wide mixture needs about 30 fractions (validation/README.md)
  CHECK(s.at("fractions_effective").get<int>() <= 35);
  for (const auto& f : s.at("fraction"))
    if (!f.at("empty").get<bool>()) CHECK(f.at("expected_dmax_over_l").get<double>() <= 0.4 + 1e-12);

  for (const std::string bad : {" --active-share 1.5", " --beta -1", " --n 1", " --fractions 5 --active-share 0.5 --beta 0.3",
                                " --boundaries 5,2", " --boundary-ratio 0.5", " --box-target 0.7", " --sphere-budget 10"}) {
    CAPTURE(bad);
    CHECK(run(bin + " setup " + mix + bad, out) != 0);
    CHECK(out.find("resos: error:") != std::string::npos);
    CHECK(std::count(out.begin(), out.end(), '\n') <= 1);
  }
  CHECK(run(bin + " setup " + dir.string() + "/missing.toml", out) != 0);
  CHECK(out.find("missing.toml") != std::string::npos);
  fs::remove_all(dir);
}

TEST_CASE("cli: without --n the samples grow to the box target; a given --n fixes them at N") {
  const fs::path dir = fresh_dir("cli_box_target");
  fs::create_directories(dir);
  const std::string bin = RESOS_BINARY;
  const std::string mix = std::string(RESOS_SOURCE_DIR) + "/examples/fuller3.toml";
  std::string out;
  auto setup_json = [&](const std::string& options) {
    const fs::path file = dir / "setup.json";
    REQUIRE(run(bin + " setup " + mix + options + " --json " + file.string(), out) == 0);
    return read_json(file).at("setup");
  };
  const json box = setup_json("");  // N = 50 000 under the default target: one packing of the whole PSD
  const double target = box.at("box_target").get<double>();
  CHECK(target == resos::default_box_target);
  CHECK(out.find("spheres per sample: N or more, to an expected d_max/L of ") != std::string::npos);
  CHECK(box.at("sphere_budget").get<std::size_t>() == resos::default_sphere_budget);
  REQUIRE(box.at("fractions_effective").get<int>() == 1);
  const json& single = box.at("fraction").at(0);
  const auto n = single.at("n").get<std::size_t>();
  CHECK(n > 50000);  // 0.42 at N
  CHECK(box.at("spheres").get<std::size_t>() == n);
  CHECK(n <= resos::default_sphere_budget);
  CHECK((single.at("expected_dmax_over_l").get<double>() <= target + 1e-12 || n == resos::default_sphere_budget));

  const json two = setup_json(" --box-target 0.15 --fractions 2 --active-share 0.5");
  std::size_t total = 0;
  for (const auto& f : two.at("fraction")) {
    if (f.at("empty").get<bool>()) continue;
    CHECK(f.at("n").get<std::size_t>() > 50000);  // both samples are above 0.15 at N (0.27 and 0.17)
    CHECK(f.at("expected_dmax_over_l").get<double>() <= 0.15 + 1e-12);
    total += f.at("n").get<std::size_t>();
  }
  CHECK(two.at("spheres").get<std::size_t>() == total);

  const json fixed = setup_json(" --n 50000");
  CHECK(fixed.at("box_target").is_null());
  CHECK(fixed.at("spheres").get<std::size_t>() == 100000);
  for (const auto& f : fixed.at("fraction"))
    if (!f.at("empty").get<bool>()) CHECK(f.at("n").get<std::size_t>() == 50000);

  const json both = setup_json(" --n 20000 --box-target 0.3 --sphere-budget 300000");
  CHECK(both.at("box_target").get<double>() == 0.3);
  CHECK(both.at("spheres").get<std::size_t>() <= 300000);
  for (const auto& f : both.at("fraction"))
    if (!f.at("empty").get<bool>()) CHECK(f.at("expected_dmax_over_l").get<double>() <= 0.3 + 1e-12);
  fs::remove_all(dir);
}

TEST_CASE("cli: resos estimate with resume gives the identical estimate and writes snapshots" * doctest::timeout(300)) {
  const fs::path dir = fresh_dir("cli_estimate");
  fs::create_directories(dir);
  const std::string bin = RESOS_BINARY;
  const std::string mix = std::string(RESOS_SOURCE_DIR) + "/examples/monodisperse.toml";
  const std::string common = bin + " estimate " + mix + " --n 300 --repeat 2 --seed 4 --threads 1 --quiet --resume " + (dir / "resume").string();
  std::string out;
  REQUIRE(run(common + " --json " + (dir / "a.json").string() + " --snapshots " + (dir / "snap").string(), out) == 0);
  CHECK(out.find("RESOS estimate of the packing density") != std::string::npos);
  CHECK(out.find("systematic error, not in the ±") != std::string::npos);  // the ± is statistical only
  // The measured error is of the method with boundary spheres: the naive estimate does not get it.
  std::string naive;
  REQUIRE(run(bin + " estimate " + mix + " --n 300 --seed 4 --threads 1 --quiet --no-boundary --no-resume", naive) == 0);
  CHECK(naive.find("RESOS estimate of the packing density") != std::string::npos);
  CHECK(naive.find("systematic error") == std::string::npos);
  const json a = read_json(dir / "a.json");
  const double mean = a.at("estimate").at("mean").get<double>();
  CHECK(mean > 0.6);  // monodisperse jamming, ~0.64 (data/validation/README.md)
  CHECK(mean < 0.68);
  CHECK(a.at("estimate").at("stderr").is_number());
  CHECK(a.at("fractions").size() == 2);
  CHECK(recompute(a).size() == 2);
  CHECK(fs::exists(dir / "snap" / "rep0000_fraction0001.h5"));
  CHECK(fs::exists(dir / "snap" / "rep0001_fraction0001.xdmf"));

  // rerun: everything from the resume directory, the same estimate to the last bit
  REQUIRE(run(common + " --json " + (dir / "b.json").string(), out) == 0);
  const json b = read_json(dir / "b.json");
  CHECK(b.at("estimate").at("mean").get<double>() == mean);
  CHECK(b.at("counts").at("resumed").get<int>() == 2);
  // another seed in the same directory is refused, and no JSON appears under the final name
  CHECK(run(bin + " estimate " + mix + " --n 300 --seed 5 --quiet --resume " + (dir / "resume").string() + " --json " + (dir / "c.json").string(), out) != 0);
  CHECK(out.find("different mixture or options") != std::string::npos);
  CHECK_FALSE(fs::exists(dir / "c.json"));
  fs::remove_all(dir);
}
TEST_CASE("cli: an interrupted estimate keeps the finished packings in .resos-resume, and the same command resumes from them" * doctest::timeout(300)) {
  const fs::path dir = fresh_dir("cli_interrupt");
  fs::create_directories(dir);
  const std::string bin = RESOS_BINARY;
  const std::string mix = std::string(RESOS_SOURCE_DIR) + "/examples/fuller3.toml";
  const std::string command = bin + " estimate " + mix + " --n 2000 --fractions 3 --repeat 2 --seed 3 --threads 1 --quiet";
  // SIGTERM once the first packing is kept (polled for up to 60 s); the exit status goes to rc.
  // (A shell's background job ignores SIGINT, and resos leaves an ignored signal ignored: Ctrl-C
  // in a terminal takes the same path as SIGTERM here.)
  const std::string script = "cd " + dir.string() + " && (" + command + " --json a.json > out.txt 2> err.txt & p=$!; i=0; " +
                             "while [ -z \"$(ls .resos-resume/*/rep0000_fraction0001.json 2>/dev/null)\" ] && [ $i -lt 1200 ]; do sleep 0.05; i=$((i+1)); done; " +
                             "kill -TERM $p; wait $p; echo $? > rc)";
  REQUIRE(std::system(script.c_str()) == 0);
  std::ifstream rc_file(dir / "rc");
  int rc = -1;
  rc_file >> rc;
  CHECK(rc == 128 + 15);  // 128 + SIGTERM, as a shell reports it
  std::ifstream err_file(dir / "err.txt");
  const std::string err(std::istreambuf_iterator<char>(err_file), {});
  CHECK(err.find("finished packing(s) are kept in .resos-resume/") != std::string::npos);
  CHECK(err.find("run the same command again") != std::string::npos);
  CHECK(!fs::exists(dir / "a.json"));  // no result under the final name
  REQUIRE(fs::exists(dir / ".resos-resume"));
  int kept = 0;
  for (const auto& sub : fs::directory_iterator(dir / ".resos-resume")) kept += resume_record_count(sub.path());
  CHECK(kept >= 1);

  // The same command resumes, completes and removes the automatic directory; the estimate is
  // that of an uninterrupted run that keeps nothing.
  std::string out;
  REQUIRE(run("cd " + dir.string() + " && " + command + " --json b.json", out) == 0);
  const json b = read_json(dir / "b.json");
  CHECK(b.at("counts").at("resumed").get<int>() == kept);
  CHECK(b.at("resume_automatic").get<bool>());
  CHECK(!fs::exists(dir / ".resos-resume"));
  REQUIRE(run("cd " + dir.string() + " && " + command + " --no-resume --json c.json", out) == 0);
  const json c = read_json(dir / "c.json");
  CHECK(c.at("estimate") == b.at("estimate"));
  CHECK(c.at("counts").at("resumed").get<int>() == 0);
  CHECK(!c.at("resume_automatic").get<bool>());
  CHECK(!fs::exists(dir / ".resos-resume"));
  fs::remove_all(dir);
}

TEST_CASE("cli: resos estimate --jobs packs repetitions side by side with the same estimate" * doctest::timeout(300)) {
  const fs::path dir = fresh_dir("cli_jobs");
  fs::create_directories(dir);
  const std::string bin = RESOS_BINARY;
  const std::string mix = std::string(RESOS_SOURCE_DIR) + "/examples/fuller1.toml";
  const std::string common = bin + " estimate " + mix + " --n 2000 --fractions 3 --repeat 3 --seed 2 --quiet";
  std::string out;
  REQUIRE(run(common + " --threads 1 --json " + (dir / "one.json").string(), out) == 0);
  REQUIRE(run(common + " --threads 2 --jobs 2 --json " + (dir / "two.json").string(), out) == 0);
  const json one = read_json(dir / "one.json"), two = read_json(dir / "two.json");
  // Every packing ran with one thread either way: the same packings, the same estimate.
  CHECK(two.at("estimate") == one.at("estimate"));
  CHECK(two.at("jobs").get<int>() == 2);
  CHECK(two.at("inputs").at("jobs").get<int>() == 2);
  CHECK(two.at("packing").at("threads").get<int>() == 1);
  REQUIRE(two.at("fractions").size() == one.at("fractions").size());
  for (std::size_t k = 0; k < one.at("fractions").size(); ++k) {
    CHECK(two.at("fractions")[k].at("status") == one.at("fractions")[k].at("status"));
    CHECK(two.at("fractions")[k].at("container") == one.at("fractions")[k].at("container"));
  }
  // More jobs than threads, or side by side on a GPU, is a one-line error.
  CHECK(run(common + " --threads 1 --jobs 2", out) != 0);
  CHECK(out.find("--jobs 2") != std::string::npos);
  CHECK(std::count(out.begin(), out.end(), '\n') <= 1);
  CHECK(run(common + " --threads 2 --jobs 2 --device gpu", out) != 0);
  CHECK(out.find("--device cpu") != std::string::npos);
  // With one repetition there is one packing at a time whatever --jobs says.
  const std::string single = bin + " estimate " + mix + " --n 2000 --fractions 3 --seed 2 --quiet --threads 1 --jobs 2";
  REQUIRE(run(single + " --json " + (dir / "single.json").string(), out) == 0);
  const json s1 = read_json(dir / "single.json");
  CHECK(s1.at("jobs").get<int>() == 1);
  CHECK(s1.at("inputs").at("jobs").get<int>() == 2);
  CHECK(s1.at("packing").at("threads").get<int>() == 1);
  fs::remove_all(dir);
}
TEST_CASE("cli: resos estimate --accuracy is applied, recorded and part of the resume fingerprint" * doctest::timeout(300)) {
  const fs::path dir = fresh_dir("cli_accuracy");
  fs::create_directories(dir);
  const std::string bin = RESOS_BINARY;
  const std::string mix = std::string(RESOS_SOURCE_DIR) + "/examples/lognormal_0.2.toml";
  const std::string common = bin + " estimate " + mix + " --n 400 --seed 2 --threads 1 --quiet --no-skip";
  std::string out;
  REQUIRE(run(common + " --accuracy fast --resume " + (dir / "resume").string() + " --json " + (dir / "fast.json").string(), out) == 0);
  REQUIRE(run(common + " --json " + (dir / "standard.json").string(), out) == 0);
  const json fast = read_json(dir / "fast.json"), standard = read_json(dir / "standard.json");
  CHECK(fast.at("inputs").at("accuracy").get<std::string>() == "fast");
  CHECK(standard.at("inputs").at("accuracy").get<std::string>() == "standard");
  CHECK(fast.at("packing").at("refine_step").get<double>() == 0.0);  // no refinement after the settle
  CHECK(standard.at("packing").at("refine_step").get<double>() > 0.0);
  // The refinement only climbs from the valid state the fast preset stops at.
  for (std::size_t k = 0; k < fast.at("fractions").size(); ++k)
    CHECK(fast.at("fractions")[k].at("packing_density").get<double>() <=
          standard.at("fractions")[k].at("packing_density").get<double>() + 1e-12);
  // Packings of another preset are not reused from the resume directory.
  CHECK(run(common + " --resume " + (dir / "resume").string(), out) != 0);
  CHECK(out.find("different mixture or options") != std::string::npos);
  CHECK(run(common + " --accuracy sloppy", out) != 0);
  CHECK(std::count(out.begin(), out.end(), '\n') <= 1);
  fs::remove_all(dir);
}
#endif
