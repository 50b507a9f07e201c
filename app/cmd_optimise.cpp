// resos optimise MIXTURE.toml (docs/optimise.md, docs/cli.md): the component shares of highest
// packing density, by RESOS estimates with common random numbers, placed by the CPM surrogate and
// steered by a response surface or a Gaussian process (--method); the optimum with its range,
// CPM's beside it, every evaluation, the diagram (plot/result_plot.py) and the optimal mixture as
// a mixture file. Ctrl-C stops it with every finished evaluation kept (app/interrupt.hpp).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "app/commands.hpp"
#include "app/engine_flags.hpp"
#include "app/interrupt.hpp"
#include "app/number_format.hpp"
#include "app/option_checks.hpp"
#include "app/python_tool.hpp"
#include "io/atomic_file.hpp"
#include "io/json_file.hpp"
#include "io/mixture_file.hpp"
#include "io/mixture_writer.hpp"
#include "io/optimise_json.hpp"
#include "io/optimise_store.hpp"
#include "io/resume_store.hpp"
#include "models/eigen_density.hpp"
#include "optimise/candidate.hpp"
#include "optimise/search.hpp"
#include "optimise/share_space.hpp"
#include "resos/estimate.hpp"
#include "resos/setup.hpp"

namespace resos::app {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;

struct OptimiseArgs {
  std::string mixture;
  std::string vary;
  std::vector<std::string> bounds;
  bool fixed = false;
  std::size_t n = 20000;
  double active_share = 0.5;
  int repeat = 2;
  std::uint64_t seed = 1;
  int threads = 0;
  int jobs = 1;
  std::string accuracy = "standard";
  double budget = 0;
  int evaluations = 0;
  double spread = 10;
  double grid = 0;
  std::string method;  // empty: surface for two members, bayes for more (bench/README.md)
  std::string eigen = "simulate";
  int eigen_n = 10000;
  std::string json_file, plot, out, resume;
  bool no_resume = false;
  bool quiet = false;
};

std::vector<std::string> split_names(const std::string& text) {
  std::vector<std::string> out;
  std::size_t start = 0;
  for (std::size_t k = 0; k <= text.size(); ++k)
    if (k == text.size() || text[k] == ',') {
      const std::string name = text.substr(start, k - start);
      if (name.empty()) throw std::invalid_argument("--vary " + text + ": an empty name (give NAME,NAME,…)");
      out.push_back(name), start = k + 1;
    }
  return out;
}

// The outputs' folders exist and --plot names a PNG or SVG file: checked before any packing.
void check_outputs(const OptimiseArgs& a) {
  for (const auto& [file, option] : {std::pair{a.json_file, "--json"}, {a.plot, "--plot"}, {a.out, "--out"}}) {
    if (file.empty()) continue;
    const fs::path parent = fs::path(file).parent_path();
    if (!parent.empty() && !fs::is_directory(parent)) throw std::invalid_argument(std::string(option) + " " + file + ": folder " + parent.string() + " does not exist");
  }
  const std::string ext = fs::path(a.plot).extension().string();
  if (!a.plot.empty() && ext != ".png" && ext != ".svg") throw std::invalid_argument("--plot " + a.plot + ": give a .png or .svg file");
  if (!a.plot.empty()) (void)plot_script("result_plot.py");
}

EstimateOptions estimate_options(const OptimiseArgs& a, int threads) {
  EstimateOptions o;
  o.repetitions = a.repeat;
  o.seed = a.seed;  // the same for every candidate: common random numbers
  o.packing.threads = a.threads;
  const int jobs = std::min(a.jobs, a.repeat);
  if (jobs > threads) throw std::invalid_argument("--jobs " + std::to_string(a.jobs) + ": more packings side by side than threads (" + std::to_string(threads) + ")");
  if (jobs > 1) o.jobs = jobs, o.packing.threads = threads / jobs;
  kernels::apply_accuracy(o.packing, parse_accuracy(a.accuracy));
  o.stop = &interrupt_requested;  // a candidate in flight stops at its next progress report
  return o;
}

// The evaluations are kept in --resume DIR, or in .resos-resume/optimise-FINGERPRINT until the
// run completes (rerunning the same command resumes); --no-resume keeps nothing.
struct OptimisePlace {
  fs::path dir;
  bool automatic = false;
  std::optional<io::FileLock> lock;
  std::optional<io::OptimiseStore> store;
};

void open_store(OptimisePlace& place, const OptimiseArgs& a, const json& inputs) {
  if (a.no_resume) return;
  place.dir = a.resume;
  if (place.dir.empty()) {
    place.dir = fs::path(".resos-resume") / ("optimise-" + io::fingerprint(inputs));
    std::error_code ec;
    fs::create_directories(place.dir, ec);
    if (!ec) place.lock.emplace(place.dir / "lock");
    if (ec || !place.lock->held()) {
      std::fprintf(stderr, "resos: warning: cannot keep evaluations in %s: an interruption loses them; use --resume DIR\n", place.dir.string().c_str());
      place.dir.clear();
      return;
    }
    place.automatic = true;
  }
  place.store.emplace(place.dir);
}

json inputs_json(const OptimiseArgs& a, const Mixture& mixture) {
  return {{"mixture", io::mixture_toml(mixture)},
          {"vary", a.vary},
          {"bounds", a.bounds},
          {"fixed", a.fixed},
          {"n", a.n},
          {"active_share", a.active_share},
          {"repeat", a.repeat},
          {"seed", a.seed},
          {"accuracy", a.accuracy},
          {"spread", a.spread},
          {"grid", a.grid},
          {"eigen", a.eigen},
          {"eigen_n", a.eigen_n},
          {"evaluations", a.evaluations},
          {"budget", a.budget}};
}

std::string shares_text(const optimise::ShareSpace& space, const optimise::Shares& s) {
  std::string out;
  for (std::size_t k = 0; k < s.size(); ++k) out += (k ? ", " : "") + space.members[k].name + " " + g(s[k], 4) + " %";
  return out;
}

void print_evaluation(const optimise::ShareSpace& space, const optimise::Evaluation& e, int index) {
  std::printf("  %3d %-7s %-48s RESOS %.5f ± %s  CPM %.5f  %6.1f s%s\n", index, e.stage.c_str(), shares_text(space, e.shares).c_str(), e.density,
              std::isfinite(e.standard_error) ? g(e.standard_error, 2).c_str() : "–", e.cpm, e.seconds, e.resumed ? " (resumed)" : "");
  std::fflush(stdout);
}

void print_result(const optimise::SearchResult& r, const optimise::ShareSpace& space, double seconds) {
  std::printf("\nCPM optimum (K = inf): %s: %.5f\n", shares_text(space, r.surrogate.optimum).c_str(), r.surrogate.density);
  if (r.evaluations.empty()) {
    std::printf("no RESOS evaluation was made\n");
    return;
  }
  const char* model = r.method == optimise::Method::bayes ? "Gaussian process" : "response surface";
  std::printf("RESOS optimum (%s): %s: %.5f ± %s\n", r.from_surface ? model : "best evaluation", shares_text(space, r.optimum).c_str(), r.density,
              g(r.standard_error, 2).c_str());
  std::printf("  within one standard error of it:");
  for (std::size_t k = 0; k < r.range.size(); ++k) std::printf("%s %s %s–%s %%", k ? "," : "", space.members[k].name.c_str(), g(r.range[k].lo, 4).c_str(), g(r.range[k].hi, 4).c_str());
  std::printf("\n  CPM at the RESOS optimum: %.5f\n", r.cpm_at_optimum);
  const auto best = std::max_element(r.evaluations.begin(), r.evaluations.end(), [](const auto& x, const auto& y) { return x.density < y.density; });
  std::printf("  best evaluation: %s: %.5f ± %s\n", shares_text(space, best->shares).c_str(), best->density, g(best->standard_error, 2).c_str());
  int resumed = 0;
  for (const auto& e : r.evaluations) resumed += e.resumed ? 1 : 0;
  std::printf("%zu evaluations (%d resumed), stopped: %s; surrogate %.2f s, total %.1f s\n", r.evaluations.size(), resumed, r.stopped.c_str(), r.surrogate.seconds, seconds);
}

void draw(const OptimiseArgs& a, const json& j) {
  fs::path data = a.json_file;
  if (data.empty()) {  // the script reads the JSON: a temporary one beside the diagram
    data = io::temporary_path(fs::path(a.plot).string() + ".json");
    io::write_json_atomically(data, j);
  }
  const int status = run_python(plot_script("result_plot.py"), {data.string(), "-o", a.plot});
  if (a.json_file.empty()) fs::remove(data);
  if (status != 0) throw std::runtime_error("--plot " + a.plot + ": plot/result_plot.py failed (exit status " + std::to_string(status) + ")");
}

struct Prepared {
  Mixture mixture;
  optimise::ShareSpace space;
  SetupOptions setup;
  EstimateOptions options;
  optimise::SearchOptions search;
  int threads = 0;
};

Prepared prepare(const OptimiseArgs& a) {
  check_outputs(a);
  Prepared p;
  p.mixture = io::read_mixture_file(a.mixture);
  optimise::ShareSpaceRequest request;
  if (!a.vary.empty()) request.vary = split_names(a.vary);
  for (const std::string& b : a.bounds) request.bounds.push_back(optimise::parse_bounds(b));
  request.fixed = a.fixed;
  p.space = optimise::make_share_space(p.mixture, request);
  p.threads = set_thread_count(a.threads);
  p.setup.n = a.n;
  p.setup.active_share = a.active_share;
  p.options = estimate_options(a, p.threads);
  // --budget or --grid alone: no cap on the evaluations; else the default K of the dimension.
  p.search.evaluations = a.evaluations > 0 ? a.evaluations : (a.budget > 0 || a.grid > 0) ? 100000 : 0;
  p.search.budget_seconds = a.budget;
  p.search.spread = a.spread;
  p.search.method = !a.method.empty() ? optimise::parse_method(a.method) : p.space.dimension() > 1 ? optimise::Method::bayes : optimise::Method::surface;
  if (a.grid > 0) {
    p.search.grid_steps = static_cast<int>(std::lround(p.space.total / a.grid));
    if (std::abs(p.search.grid_steps * a.grid - p.space.total) > 1e-6 * p.space.total)
      throw std::invalid_argument("--grid " + g(a.grid) + ": the step must divide the varied total of " + g(p.space.total) + " %");
    p.search.steps = p.search.grid_steps * std::max(1, optimise::lattice_steps(p.space) / p.search.grid_steps);  // the grid on the lattice
  }
  return p;
}

// The search under the interrupt handler: a first SIGINT/SIGTERM stops the candidate in flight
// (its finished packings stay kept) and ends the command with what the store holds.
optimise::SearchResult search_interruptible(const Prepared& p, const optimise::CpmSurrogate& surrogate, const optimise::CandidateEstimator& estimator,
                                            const OptimisePlace& place) {
  const InterruptHandler on_signal;
  try {
    return optimise::search(p.space, surrogate, estimator, p.search);
  } catch (const EstimateInterrupted&) {
    std::fflush(stdout);
    if (!place.store) throw Interrupted("interrupted: nothing was kept (--no-resume)", interrupt_exit_status());
    throw Interrupted("interrupted: " + std::to_string(place.store->count()) + " evaluation(s) and " + std::to_string(place.store->packing_count()) +
                          " finished packing(s) of the candidate in flight are kept in " + place.dir.string() +
                          "; run the same command again to resume from them",
                      interrupt_exit_status());
  }
}

void run_optimise(const OptimiseArgs& a) {
  const auto t0 = std::chrono::steady_clock::now();
  Prepared p = prepare(a);
  models::EigenSimulationOptions so;
  so.n = a.eigen_n, so.seed = a.seed, so.threads = a.threads;
  if (!a.quiet) so.log = [](const std::string& line) { std::fprintf(stderr, "%s\n", line.c_str()); };
  models::EigenDensitySimulator simulator(so);
  const optimise::CpmSurrogate surrogate(p.mixture, p.space, a.eigen == "simulate" ? &simulator : nullptr);
  OptimisePlace place;
  json inputs = inputs_json(a, p.mixture);
  inputs["method"] = optimise::to_string(p.search.method);
  open_store(place, a, inputs);
  const EstimateHooks hooks;
  const optimise::CandidateEstimator estimator(p.mixture, p.space, p.setup, p.options, hooks, place.store ? &*place.store : nullptr);
  if (!a.quiet) {
    std::printf("optimise %s: %zu members, N = %zu, R = %d, seed %llu (the same for every candidate)%s\n", p.mixture.name.c_str(), p.space.members.size(), a.n,
                a.repeat, static_cast<unsigned long long>(a.seed), place.automatic ? "" : "");
    if (!place.dir.empty()) std::printf("evaluations are kept in %s%s\n", place.dir.string().c_str(), place.automatic ? " until the run completes" : "");
    p.search.on_evaluation = [&p](const optimise::Evaluation& e, int index) { print_evaluation(p.space, e, index); };
  }
  const optimise::SearchResult r = search_interruptible(p, surrogate, estimator, place);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  print_result(r, p.space, seconds);
  json j = io::to_json(r, p.space, p.mixture);
  j["command"] = "optimise";
  j["mixture"] = {{"name", p.mixture.name}, {"source", a.mixture}, {"unit", p.mixture.unit}};
  j["inputs"] = inputs;
  j["inputs"].erase("mixture");
  j["seconds"] = seconds;
  j["threads"] = p.threads;
  j["resume_dir"] = place.dir.string();
  if (!a.json_file.empty()) io::write_json_atomically(a.json_file, j);
  if (!a.out.empty() && !r.evaluations.empty())
    io::write_mixture_file(a.out, optimise::with_shares(p.mixture, p.space, r.optimum),
                           "The densest shares found by resos optimise " + a.mixture + " (RESOS " + g(r.density, 5) + " ± " + g(r.standard_error, 2) + ")");
  if (!a.plot.empty()) draw(a, j);
  if (place.automatic) {
    std::error_code ec;
    place.lock.reset();
    fs::remove_all(place.dir, ec);
  }
}

}  // namespace

void add_optimise_command(CLI::App& app) {
  using checks::Bound;
  constexpr double huge = std::numeric_limits<double>::max();
  auto a = std::make_shared<OptimiseArgs>();
  CLI::App* cmd = app.add_subcommand("optimise", "the component shares of highest packing density (RESOS with common random numbers, CPM surrogate, response surface)");
  cmd->add_option("mixture", a->mixture, "mixture file (TOML)")->required();
  cmd->add_option("--vary", a->vary, "components whose shares vary, NAME,NAME,… (default: all)");
  cmd->add_option("--bounds", a->bounds, "NAME=LO:HI: a varied component's share range, percent of the mixture (repeatable)");
  cmd->add_flag("--fixed", a->fixed, "the components not varied keep their shares (default: they keep their ratio, their total free)");
  cmd->add_option("--n", a->n, "spheres per packing N (default 20000)")->transform(checks::integer(2, 100'000'000));
  cmd->add_option("--active-share", a->active_share, "active share K/N in (0, 1) (default 0.5)")->check(checks::real(0.0, Bound::open, 1.0, Bound::open));
  cmd->add_option("--repeat", a->repeat, "repetitions R of each estimate (default 2)")->transform(checks::integer(1, 100000));
  cmd->add_option("--seed", a->seed, "seed of every candidate's samples and packings (default 1)")->transform(checks::seed());
  cmd->add_option("--threads", a->threads, "threads (default: all)")->transform(checks::integer(0, checks::max_threads));
  cmd->add_option("--jobs", a->jobs, "repetitions packed side by side (default 1)")->transform(checks::integer(1, 4096));
  add_accuracy_option(cmd, a->accuracy);
  auto* budget = cmd->add_option("--budget", a->budget, "seconds: no evaluation starts once they are spent")->check(checks::real(0.0, Bound::open, huge, Bound::closed));
  cmd->add_option("--evaluations", a->evaluations, "most RESOS evaluations K (default: the surface's terms + 5)")->transform(checks::integer(1, 100000))->excludes(budget);
  cmd->add_option("--spread", a->spread, "percent: the first candidates' distance from CPM's optimum (default 10)")->check(checks::real(0.0, Bound::open, 100.0, Bound::closed));
  cmd->add_option("--grid", a->grid, "percent: evaluate every point of this share lattice instead of searching")->check(checks::real(0.0, Bound::open, 100.0, Bound::closed));
  cmd->add_option("--method", a->method, "how candidates are proposed after the first design: surface or bayes (default: surface for two members, bayes for more)")
      ->check(CLI::IsMember({"surface", "bayes"}));
  cmd->add_option("--eigen", a->eigen, "the surrogate's eigen-densities: simulate (default) or file")->check(CLI::IsMember({"simulate", "file"}));
  cmd->add_option("--eigen-n", a->eigen_n, "spheres per eigen-density simulation (default 10000)")->transform(checks::integer(2, 100'000'000));
  cmd->add_option("--json", a->json_file, "write the results as JSON to FILE")->check(checks::output_file());
  cmd->add_option("--plot", a->plot, "draw the diagram to FILE.png or FILE.svg")->check(checks::output_file());
  cmd->add_option("--out", a->out, "write the optimal mixture to BEST.toml")->check(checks::output_file());
  cmd->add_option("--resume", a->resume, "keep each evaluation in DIR and reuse what is there (default: .resos-resume/optimise-FINGERPRINT until the run completes)")
      ->check(checks::output_folder());
  cmd->add_flag("--no-resume", a->no_resume, "keep no evaluations on disk");
  cmd->add_flag("--quiet", a->quiet, "no progress lines");
  cmd->callback([a] { run_optimise(*a); });
}

}  // namespace resos::app
