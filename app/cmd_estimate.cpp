// resos setup / resos estimate (docs/method.md §1–§6, docs/cli.md): the dry run of the
// fractions and the RESOS estimate of the packing density, with its report, JSON, snapshots and
// resume directory.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <limits>
#include <memory>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "app/commands.hpp"
#include "app/engine_flags.hpp"
#include "app/interrupt.hpp"
#include "app/number_format.hpp"
#include "app/option_checks.hpp"
#include "app/progress_line.hpp"
#include "io/estimate_json.hpp"
#include "io/json_file.hpp"
#include "io/mixture_file.hpp"
#include "io/resume_store.hpp"
#include "io/snapshot.hpp"
#include "models/eigen_density.hpp"
#include "models/models.hpp"
#include "models/models_json.hpp"
#include "resos/estimate.hpp"
#include "resos/mixture.hpp"
#include "resos/setup.hpp"
#include "resos/systematic_error.hpp"
#ifdef RESOS_HAVE_MPI
#include "farm/mpi_farm.hpp"
#endif

namespace resos::app {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;

struct SetupArgs {
  std::string mixture;
  std::size_t n = 50000;
  int fractions = 0;
  double active_share = 0;
  double beta = 0;
  std::string boundaries;
  bool fraction_per_class = false;
  bool equal_weight = false;
  double dmax_over_l = default_dmax_over_l_limit;
  std::string boundary_ratio;
  double density_guess = default_density_guess;
  bool no_boundary = false;
  double box_target = default_box_target;
  std::size_t sphere_budget = default_sphere_budget;
  std::string json;
  CLI::Option* n_option = nullptr;
  CLI::Option* box_target_option = nullptr;
  CLI::Option* sphere_budget_option = nullptr;
  CLI::Option* fractions_option = nullptr;
  CLI::Option* active_share_option = nullptr;
  CLI::Option* beta_option = nullptr;
};

struct EstimateArgs : SetupArgs {
  int repeat = 1;
  std::uint64_t seed = 1;
  int threads = 0;
  int jobs = 1;
  std::string snapshots;
  std::string resume;
  bool no_resume = false;
  bool no_skip = false;
  double skip_bound = default_skip_bound;
  double overlap = 1e-4;
  std::string device = "cpu";
  std::string anneal = "off";
  std::string contact_law = "weighted";
  std::string accuracy = "standard";
  std::string compare;
  bool quiet = false;
};

// "inf" / "infinity" (any case) or a number ≥ 1 (checks::parse_ratio).
double parse_ratio(const std::string& text) {
  double x = 0;
  if (const std::string problem = checks::parse_ratio(text, x); !problem.empty()) throw std::invalid_argument("--boundary-ratio: " + problem);
  return x;
}

// "0.5,1,2" (commas or blanks) → diameters (checks::parse_positive_list).
std::vector<double> parse_list(const std::string& text) {
  std::vector<double> out;
  if (const std::string problem = checks::parse_positive_list(text, out); !problem.empty()) throw std::invalid_argument("--boundaries: " + problem);
  return out;
}

void add_setup_options(CLI::App* cmd, SetupArgs& a) {
  using checks::Bound;
  constexpr double huge = std::numeric_limits<double>::max();
  a.n_option = cmd->add_option("--n", a.n, "spheres per packing N (default 50000, raised per sample to the box target; given alone, every sample holds N)")
                   ->transform(checks::integer(2, 100'000'000));
  a.box_target_option = cmd->add_option("--box-target", a.box_target,
                                         "expected d_max/L a sample is given more spheres to reach, in (0, 0.5] (default 0.2 without --n)")
                            ->check(checks::real(0.0, Bound::open, 0.5, Bound::closed));
  a.sphere_budget_option = cmd->add_option("--sphere-budget", a.sphere_budget, "most spheres the samples of one repetition hold under the box target (default 500000)")
                               ->transform(checks::integer(2, 1'000'000'000));
  a.fractions_option = cmd->add_option("--fractions", a.fractions, "number of fractions m")->transform(checks::integer(1, max_fractions));
  a.active_share_option = cmd->add_option("--active-share", a.active_share, "active share K/N in (0, 1) (default 0.5 when m is not given)")
                              ->check(checks::real(0.0, Bound::open, 1.0, Bound::open));
  a.beta_option = cmd->add_option("--beta", a.beta,
                                  "mean count β of the largest class in the last sample (default 1: the smallest that guarantees one)")
                      ->check(checks::real(0.0, Bound::open, huge, Bound::closed));
  cmd->add_option("--boundaries", a.boundaries, "user fraction boundaries t_1,…,t_{m−1} (diameters in the mixture's unit)")
      ->check(checks::positive_list());
  cmd->add_flag("--fraction-per-class", a.fraction_per_class, "one fraction per class of the PSD");
  cmd->add_flag("--equal-weight", a.equal_weight, "equal-weight fractions t_i = F⁻¹(i/m) (needs --fractions)");
  cmd->add_option("--dmax-over-l", a.dmax_over_l, "limit of the expected d_max/L that sets each boundary window, in (0, 0.5] (default 0.4)")
      ->check(checks::real(0.0, Bound::open, 0.5, Bound::closed));
  cmd->add_option("--boundary-ratio", a.boundary_ratio, "boundary window ρ for every fraction, ≥ 1, or inf for (t_{i−1}, T] (overrides the limit)")
      ->check(checks::ratio());
  cmd->add_option("--density-guess", a.density_guess, "packing density assumed to estimate L before packing, in (0, 1] (default 0.74)")
      ->check(checks::real(0.0, Bound::open, 1.0, Bound::closed));
  cmd->add_flag("--no-boundary", a.no_boundary, "pack the active spheres only (naive hierarchical estimate)");
  cmd->add_option("--json", a.json, "write the results as JSON to FILE")->check(checks::output_file());
}

// docs/method.md §2, "Spheres per sample": on by default; a given --n alone fixes every sample at N.
bool box_target_on(const SetupArgs& a) { return !a.n_option->count() || a.box_target_option->count() || a.sphere_budget_option->count(); }

SetupOptions setup_options(const SetupArgs& a) {
  SetupOptions o;
  o.n = a.n;
  if (a.fractions_option->count()) o.fractions = a.fractions;
  if (a.active_share_option->count()) o.active_share = a.active_share;
  if (a.beta_option->count()) o.beta = a.beta;
  if (!a.boundaries.empty()) o.boundaries = parse_list(a.boundaries);
  o.fraction_per_class = a.fraction_per_class;
  o.equal_weight = a.equal_weight;
  o.dmax_over_l_limit = a.dmax_over_l;
  if (!a.boundary_ratio.empty()) o.boundary_ratio = parse_ratio(a.boundary_ratio);
  o.density_guess = a.density_guess;
  o.no_boundary = a.no_boundary;
  if (box_target_on(a)) o.box_target = a.box_target;
  o.sphere_budget = a.sphere_budget;
  return o;
}

void print_setup(const Mixture& mixture, const std::string& path, const Setup& s) {
  std::printf("%s (%s), diameters in %s\n", mixture.name.c_str(), path.c_str(), mixture.unit.c_str());
  std::printf("setup (%s): N = %zu, largest diameter T = %s with p(τ) = %s\n", s.mode.c_str(), s.n, g(s.largest, 6).c_str(),
              g(s.largest_probability).c_str());
  if (s.mode == "active_share" || s.mode == "single")
    std::printf("  K/N = %s, β = %s; m = %d fractions, %d non-empty (effective m)\n", g(s.active_share, 6).c_str(), g(s.beta).c_str(), s.fractions,
                s.effective);
  else
    std::printf("  m = %d fractions, %d non-empty (effective m)\n", s.fractions, s.effective);
  std::printf("  largest class in the last sample: %s spheres on average; windows: expected d_max/L ≤ %s (L³ = V/%s)%s\n",
              g(s.beta_effective).c_str(), g(s.dmax_over_l_limit).c_str(), g(s.density_guess).c_str(),
              s.no_boundary ? "; no boundary spheres" : "");
  if (s.box_target > 0)
    std::printf("  spheres per sample: N or more, to an expected d_max/L of %s, %zu in all (sphere budget %zu)\n", g(s.box_target).c_str(), s.spheres(),
                s.sphere_budget);
  std::printf("  %4s %11s %11s %10s %9s %9s %10s %10s %8s %7s %7s %9s\n", "i", "t_{i-1}", "t_i", "p_i", "active", "boundary", "d_min", "d_max",
              "ratio", "rho", "dmax/L", "spheres");
  for (const auto& f : s.fraction) {
    if (f.empty) {
      std::printf("  %4d %11s %11s %10s  %s\n", f.index, g(f.lower, 5).c_str(), g(f.upper, 5).c_str(), "0", f.merged ? "(merged into the next)" : "(empty)");
      continue;
    }
    std::printf("  %4d %11s %11s %10s %9.1f %9.1f %10s %10s %8s %7s %7s %9zu%s\n", f.index, g(f.lower, 5).c_str(), g(f.upper, 5).c_str(),
                g(f.p).c_str(), f.expected_active, f.expected_boundary, g(f.d_min, 5).c_str(), g(f.d_max, 5).c_str(), g(f.size_ratio).c_str(),
                g(f.boundary_ratio, 3).c_str(), g(f.expected_dmax_over_l, 3).c_str(), f.n, f.over_limit ? " !" : "");
  }
  for (const auto& note : s.notes) std::printf("  note: %s\n", note.c_str());
}

// Fails before any packing if an output cannot be written where asked.
void check_output_folder(const std::string& file, const char* option) {
  if (file.empty()) return;
  const fs::path parent = fs::path(file).parent_path();
  if (!parent.empty() && !fs::is_directory(parent))
    throw std::invalid_argument(std::string(option) + " " + file + ": folder " + parent.string() + " does not exist");
}

void run_setup(const SetupArgs& a) {
  const std::string path = a.mixture;
  check_output_folder(a.json, "--json");
  const Mixture mixture = io::read_mixture_file(path);
  const NumberDistribution psd = number_distribution(mixture);
  const Setup setup = make_setup_within_limit(psd, setup_options(a));
  print_setup(mixture, path, setup);
  if (!a.json.empty()) {
    json j = {{"command", "setup"}, {"mixture", {{"name", mixture.name}, {"source", path}, {"unit", mixture.unit}}}, {"setup", io::to_json(setup)}};
    io::write_json_atomically(a.json, j);
  }
}

// The sphere's own fraction: the index i with t_{i−1} < d ≤ t_i.
std::vector<std::int32_t> fraction_ids(const Setup& s, const std::vector<double>& d) {
  std::vector<std::int32_t> out(d.size(), 0);
  for (std::size_t j = 0; j < d.size(); ++j)
    for (const auto& f : s.fraction)
      if (!f.empty && d[j] > f.lower && d[j] <= f.upper) {
        out[j] = f.index;
        break;
      }
  return out;
}

// Compare with the analytical models (docs/models.md): eigen-densities from the mixture file, or
// simulated by the engine ("simulate"). Returns the JSON block and prints the table.
json compare_with_models(const std::string& mode, const Mixture& mixture, const EstimateResult& r, const EstimateArgs& a) {
  if (mode != "file" && mode != "simulate") throw std::invalid_argument("--compare " + mode + ": use file or simulate");
  std::vector<models::ModelClass> classes = models::model_classes(size_classes(mixture));
  std::unique_ptr<models::EigenDensitySimulator> simulator;
  if (mode == "simulate") {
    models::EigenSimulationOptions so;
    so.seed = a.seed;
    so.threads = a.threads;
    so.max_relative_overlap = a.overlap;
    if (!a.quiet) so.log = [](const std::string& line) { std::fprintf(stderr, "%s\n", line.c_str()); };
    simulator = std::make_unique<models::EigenDensitySimulator>(so);
    models::simulate_eigen_densities(classes, *simulator, /*replace_all=*/true);
  }
  models::ModelOptions mo;
  mo.compaction_index = std::numeric_limits<double>::infinity();  // simulated packings compare with the virtual packing density
  const models::ModelResults m = models::evaluate_models(classes, mo);
  std::vector<models::ReferenceRow> rows{{"RESOS", r.mean, std::isfinite(r.standard_error) ? std::optional<double>(r.standard_error) : std::nullopt}};
  std::printf("\ncomparison with the analytical models (K = inf, eigen-densities %s):\n", mode == "file" ? "from the mixture file" : "simulated");
  std::fputs(models::format_models_table(m, mixture.unit, rows).c_str(), stdout);
  json j = models::to_json(m);
  j["eigen_source"] = mode;
  return j;
}

// The models must run before anything is packed when their eigen-densities come from the file.
void check_models_from_file(const Mixture& mixture) {
  models::ModelOptions mo;
  mo.compaction_index = std::numeric_limits<double>::infinity();
  try {
    (void)models::evaluate_models(models::model_classes(size_classes(mixture)), mo);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(std::string("--compare file: ") + e.what() + "; with resos estimate: --compare simulate");
  }
}

// The estimate's options from the command line; `threads` is the count in force.
EstimateOptions estimate_options(const EstimateArgs& a, int threads) {
  EstimateOptions o;
  o.repetitions = a.repeat;
  o.seed = a.seed;
  o.skip = !a.no_skip;
  o.skip_bound = a.skip_bound;
  o.packing.threads = a.threads;
  // --jobs: repetitions side by side (docs/method.md §6), the threads shared out among them.
  // More jobs than repetitions is no error: the spare jobs have nothing to pack.
  const int jobs = std::min(a.jobs, a.repeat);
  if (jobs > threads)
    throw std::invalid_argument("--jobs " + std::to_string(a.jobs) + ": more packings side by side than threads (" + std::to_string(threads) + ")");
  if (jobs > 1) {
    if (a.device != "cpu") throw std::invalid_argument("--jobs " + std::to_string(a.jobs) + ": side-by-side packings run on the CPU; use --device cpu or --jobs 1");
    o.jobs = jobs;
    o.packing.threads = threads / jobs;
  }
  kernels::apply_accuracy(o.packing, parse_accuracy(a.accuracy));
  if (!(a.overlap > 0.0 && a.overlap < 1.0)) throw std::invalid_argument("--overlap: the relative overlap tolerance must lie in (0, 1)");
  o.packing.max_relative_overlap = a.overlap;
  o.packing.device = parse_device(a.device);
  o.packing.anneal = parse_anneal(a.anneal);
  o.packing.contact_law = parse_contact_law(a.contact_law);
  o.stop = &interrupt_requested;
  return o;
}

// Where the finished packings are kept: --resume DIR, or without it .resos-resume/FINGERPRINT
// of the working folder until the run completes (after a Ctrl-C or a crash the same command
// resumes from them); --no-resume keeps nothing. One run at a time uses the automatic folder (a
// lock file inside); a second run of the same inputs in the same folder keeps nothing rather
// than share it.
struct ResumePlace {
  fs::path dir;  // empty: nothing kept
  bool automatic = false;
  std::optional<io::FileLock> lock;
  std::optional<io::ResumeStore> store;
};

void open_resume(ResumePlace& place, const EstimateArgs& a, const NumberDistribution& psd, const Setup& setup, const EstimateOptions& o) {
  place.dir = a.resume;
  if (!a.resume.empty()) {  // one run at a time writes it (docs/cluster.md)
    std::error_code ec;
    fs::create_directories(place.dir, ec);
    if (ec) throw std::invalid_argument("--resume " + a.resume + ": cannot create it: " + ec.message());
    place.lock.emplace(place.dir / "lock");
    if (!place.lock->held())
      throw std::invalid_argument("--resume " + a.resume + ": another run is writing it (" + (place.dir / "lock").string() + " is locked)");
  }
  if (a.resume.empty() && !a.no_resume) {
    const fs::path dir = fs::path(".resos-resume") / io::fingerprint(io::resume_inputs(psd, setup, o));
    std::error_code ec;
    fs::create_directories(dir, ec);
    if (!ec) place.lock.emplace(dir / "lock");
    if (ec || !place.lock->held())
      std::fprintf(stderr, "resos: warning: cannot keep finished packings in %s (%s): an interruption loses them; use --resume DIR\n",
                   dir.string().c_str(), ec ? ec.message().c_str() : "another run of the same inputs uses it");
    else
      place.dir = dir, place.automatic = true;
  }
}

void print_start(const EstimateArgs& a, const EstimateOptions& o, int threads, const ResumePlace& place) {
  const std::string side = o.jobs > 1 ? ", " + std::to_string(o.jobs) + " side by side with " + std::to_string(o.packing.threads) + " each" : "";
  std::printf("estimate: R = %d repetition%s, seed %llu, %d thread%s%s, skip/abort %s\n", a.repeat, a.repeat == 1 ? "" : "s",
              static_cast<unsigned long long>(a.seed), threads, threads == 1 ? "" : "s", side.c_str(),
              o.skip ? ("on (b = " + g(o.skip_bound) + ")").c_str() : "off");
  if (place.automatic)
    std::printf("finished packings are kept in %s until the run completes: after an interruption the same command resumes from them\n",
                place.dir.string().c_str());
  std::fflush(stdout);
}

// Progress lines and one line per finished fraction and repetition, on stderr.
std::function<void(const EstimateEvent&)> progress_report(ProgressLine& line) {
  return [&line](const EstimateEvent& e) {
    switch (e.kind) {
      case EstimateEventKind::packing_progress:
        line.show("  rep " + std::to_string(e.repetition + 1) + " fraction " + std::to_string(e.fraction->index) + " (" +
                      std::to_string(e.position) + "/" + std::to_string(e.count) + "): ",
                  *e.progress);
        break;
      case EstimateEventKind::fraction_finished: {
        const FractionOutcome& f = *e.outcome;
        line.clear();
        std::fprintf(stderr, "  rep %d fraction %d (%d/%d): %-7s %-11s local density %s, partial estimate %.5f, %.1f s%s\n", e.repetition + 1,
                     f.fraction, e.position, e.count, to_string(f.status), to_string(f.branch), g(f.local_density).c_str(), f.partial_estimate,
                     f.seconds, f.resumed ? " (resumed)" : "");
        for (const auto& w : f.warnings) std::fprintf(stderr, "    warning: %s\n", w.c_str());
        break;
      }
      case EstimateEventKind::repetition_finished:
        std::fprintf(stderr, "  repetition %d: estimate %.5f (%.1f s)\n", e.repetition + 1, e.repetition_outcome->estimate,
                     e.repetition_outcome->seconds);
        break;
      default: break;
    }
  };
}

// The --snapshots file of one packing: DIR/repRRRR_fractionFFFF.h5.
fs::path snapshot_file(const EstimateArgs& a, int repetition, int fraction) {
  char name[64];
  std::snprintf(name, sizeof name, "rep%04d_fraction%04d.h5", repetition, fraction);
  return fs::path(a.snapshots) / name;
}

// One H5MD snapshot per fresh packing in the --snapshots folder; every name it may write is
// checked first, so a bad one fails the run before the first packing, not after it.
std::function<void(const FractionPacking&)> snapshot_writer(const EstimateArgs& a, const Mixture& mixture, const std::string& path, const Setup& setup) {
  fs::create_directories(a.snapshots);
  for (int repetition = 0; repetition < a.repeat; ++repetition)
    for (const auto& f : setup.fraction)
      if (!f.empty) io::check_snapshot_path(snapshot_file(a, repetition, f.index));
  return [&a, &mixture, path, &setup](const FractionPacking& p) {
    const std::vector<std::int32_t> ids = fraction_ids(setup, p.sample.diameter);  // the snapshot holds spans
    io::Snapshot s;
    s.box_length = p.packing.box_length;
    s.x = p.packing.x;
    s.y = p.packing.y;
    s.z = p.packing.z;
    s.diameter = p.sample.diameter;
    s.active = p.sample.active;
    s.fraction = ids;
    s.unit = mixture.unit;
    s.text_parameters = {{"command", "resos estimate"}, {"mixture", mixture.name}, {"source", path}, {"status", to_string(p.outcome.status)}};
    s.number_parameters = {{"repetition", p.outcome.repetition},       {"fraction", p.outcome.fraction},
                           {"lower", p.fraction.lower},                {"upper", p.fraction.upper},
                           {"p", p.fraction.p},                        {"boundary_ratio", p.fraction.boundary_ratio},
                           {"packing_density", p.packing.packing_density}, {"local_density", p.outcome.local_density},
                           {"seed", static_cast<double>(a.seed)},      {"n", static_cast<double>(p.fraction.n)}};
    io::write_snapshot(snapshot_file(a, p.outcome.repetition, p.outcome.fraction), s);
  };
}

// How the estimate is run: resos::estimate in this process, or the MPI task farm over the ranks.
using Estimator = std::function<EstimateResult(const NumberDistribution&, const Setup&, const EstimateOptions&, const EstimateHooks&)>;

// The estimate under the interrupt handler: a first SIGINT/SIGTERM ends it with what it kept.
EstimateResult run_interruptible(const NumberDistribution& psd, const Setup& setup, const EstimateOptions& o, const EstimateHooks& hooks,
                                 ProgressLine& line, const ResumePlace& place, const Estimator& run) {
  const InterruptHandler on_signal;
  try {
    return run(psd, setup, o, hooks);
  } catch (const EstimateInterrupted&) {
    line.clear();
    const int status = interrupt_exit_status();
    if (place.dir.empty()) throw Interrupted("interrupted: nothing was kept (--no-resume)", status);
    throw Interrupted("interrupted: " + std::to_string(io::resume_record_count(place.dir)) + " finished packing(s) are kept in " +
                          place.dir.string() + "; run the same command again to resume from them",
                      status);
  }
}

// The per-fraction table: one repetition's fractions, or the means over the repetitions.
void print_fraction_table(const EstimateResult& r, const Setup& setup) {
  std::printf("\n%4s %11s %11s %9s %9s %8s %12s %-9s %-11s %9s\n", "i", "t_{i-1}", "t_i", "active", "boundary", "dmax/L", "local dens.", "status",
              "branch", "time (s)");
  if (r.repetitions.size() == 1) {
    for (const auto& f : r.repetitions[0].fractions) {
      const auto& s = setup.fraction[static_cast<std::size_t>(f.fraction - 1)];
      std::printf("%4d %11s %11s %9zu %9zu %8s %12s %-9s %-11s %9.2f\n", f.fraction, g(s.lower, 5).c_str(), g(s.upper, 5).c_str(), f.active,
                  f.boundary, g(f.dmax_over_l, 3).c_str(), g(f.local_density, 5).c_str(), to_string(f.status), to_string(f.branch), f.seconds);
    }
    return;
  }
  for (std::size_t k = 0; k < r.fractions.size(); ++k) {
    const auto& sum = r.fractions[k];
    const auto& s = setup.fraction[static_cast<std::size_t>(sum.fraction - 1)];
    double active = 0, boundary = 0;
    for (const auto& rep : r.repetitions) active += static_cast<double>(rep.fractions[k].active), boundary += static_cast<double>(rep.fractions[k].boundary);
    const double R = static_cast<double>(r.repetitions.size());
    char status[48], branch[32], local[48];
    std::snprintf(status, sizeof status, "%dp/%da/%ds", sum.packed, sum.aborted, sum.skipped);
    std::snprintf(branch, sizeof branch, "%d/%d ctrl", sum.controlling, static_cast<int>(R));
    std::snprintf(local, sizeof local, "%s±%s", g(sum.local_density_mean, 4).c_str(), g(sum.local_density_stderr, 2).c_str());
    std::printf("%4d %11s %11s %9.1f %9.1f %8s %12s %-9s %-11s %9.2f\n", sum.fraction, g(s.lower, 5).c_str(), g(s.upper, 5).c_str(), active / R,
                boundary / R, g(s.expected_dmax_over_l, 3).c_str(), local, status, branch, sum.seconds);
  }
  std::printf("(means over %zu repetitions; status: packed/aborted/skipped; d_max/L expected)\n", r.repetitions.size());
}

// Report: per-fraction table, the estimate ± standard error, the systematic error, counts and time.
void print_report(const EstimateResult& r, const Setup& setup, double seconds) {
  print_fraction_table(r, setup);
  std::printf("\nRESOS estimate of the packing density: %.5f", r.mean);
  if (std::isfinite(r.standard_error))
    std::printf(" ± %.5f (standard error, R = %zu)\n", r.standard_error, r.repetitions.size());
  else
    std::printf(" (one repetition: no standard error; use --repeat)\n");
  // The ± is statistical only; say what the validation runs measured of the systematic error.
  if (!r.setup.no_boundary) std::printf("%s\n", systematic_error_line().c_str());
  std::printf("packings: %d packed, %d aborted, %d skipped, %d resumed; time saved by skip/abort ≈ %.1f s; packing %.1f s, total %.1f s\n", r.packed,
              r.aborted, r.skipped, r.resumed, r.seconds_saved, r.packing_seconds, seconds);
  for (const auto& note : r.notes) std::printf("note: %s\n", note.c_str());
}

// The command line as given, beside the estimate in the JSON.
json inputs_json(const EstimateArgs& a) {
  const bool box = box_target_on(a);
  return {{"n", a.n},
          {"box_target", box ? json(a.box_target) : json(nullptr)},
          {"sphere_budget", box ? json(a.sphere_budget) : json(nullptr)},
          {"fractions", a.fractions_option->count() ? json(a.fractions) : json(nullptr)},
          {"active_share", a.active_share_option->count() ? json(a.active_share) : json(nullptr)},
          {"beta", a.beta_option->count() ? json(a.beta) : json(nullptr)},
          {"boundaries", a.boundaries},
          {"fraction_per_class", a.fraction_per_class},
          {"equal_weight", a.equal_weight},
          {"dmax_over_l", a.dmax_over_l},
          {"boundary_ratio", a.boundary_ratio},
          {"density_guess", a.density_guess},
          {"no_boundary", a.no_boundary},
          {"repeat", a.repeat},
          {"seed", a.seed},
          {"threads", a.threads},
          {"jobs", a.jobs},
          {"no_skip", a.no_skip},
          {"skip_bound", a.skip_bound},
          {"overlap", a.overlap},
          {"device", a.device},
          {"anneal", a.anneal},
          {"contact_law", a.contact_law},
          {"accuracy", a.accuracy},
          {"resume", a.resume},
          {"snapshots", a.snapshots}};
}

struct EstimateRun {
  const EstimateArgs& args;
  std::string path;  // the mixture file
  Mixture mixture;
  NumberDistribution psd;
  Setup setup;
  int threads = 0;
};

void write_estimate_json(const EstimateRun& run, const EstimateResult& r, bool automatic_resume, const json& models_json) {
  json j = io::to_json(r);
  j["command"] = "estimate";
  j["mixture"] = {{"name", run.mixture.name}, {"source", run.path}, {"unit", run.mixture.unit}};
  j["threads"] = run.threads;
  j["inputs"] = inputs_json(run.args);
  j["distribution"] = {{"diameter", run.psd.diameter}, {"probability", run.psd.probability}};
  j["resume_automatic"] = automatic_resume;  // resume_dir was .resos-resume/…, removed now that the run completed
  if (!models_json.is_null()) j["models"] = models_json;
  io::write_json_atomically(run.args.json, j);
}

// Completed, and its outputs written: the automatic resume directory has served.
void remove_automatic_resume(const ResumePlace& place) {
  if (!place.automatic) return;
  std::error_code ec;
  fs::remove_all(place.dir, ec);
  fs::remove(place.dir.parent_path(), ec);  // only if no other run keeps packings there
}

EstimateRun load_run(const EstimateArgs& a) {
  EstimateRun run{a, a.mixture.empty() ? std::string(default_mixture_path()) : a.mixture, {}, {}, {}, 0};
  check_output_folder(a.json, "--json");
  if (!a.compare.empty() && a.compare != "file" && a.compare != "simulate") throw std::invalid_argument("--compare " + a.compare + ": use file or simulate");
  run.threads = set_thread_count(a.threads);
  run.mixture = io::read_mixture_file(run.path);
  run.psd = number_distribution(run.mixture);
  run.setup = make_setup_within_limit(run.psd, setup_options(a));
  if (a.compare == "file") check_models_from_file(run.mixture);  // fail before packing if the models cannot run
  return run;
}

void run_estimate(const EstimateArgs& a, const Estimator& estimator = estimate, int ranks = 1) {
  const auto t0 = std::chrono::steady_clock::now();
  const EstimateRun run = load_run(a);
  EstimateOptions o = estimate_options(a, run.threads);
  if (ranks > 1) o.packing.threads = run.threads;  // every rank packs with T threads, from a thread of its own on rank 0
  ResumePlace place;
  open_resume(place, a, run.psd, run.setup, o);
  if (!a.quiet) {
    print_setup(run.mixture, run.path, run.setup);
    print_start(a, o, run.threads, place);
  }
  check_estimate_options(run.setup, o);  // before the store writes to a resume directory
  EstimateHooks hooks;
  ProgressLine line(a.quiet);
  if (!a.quiet) hooks.on_event = progress_report(line);
  if (!a.snapshots.empty()) hooks.on_packing = snapshot_writer(a, run.mixture, run.path, run.setup);
  const EstimateResult r = [&] {
    if (!place.dir.empty()) place.store.emplace(place.dir, run.psd, run.setup, o);
    hooks.store = place.store ? &*place.store : nullptr;
    return run_interruptible(run.psd, run.setup, o, hooks, line, place, estimator);
  }();
  print_report(r, run.setup, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  // --compare: the analytical models of models/ beside the estimate.
  const json models_json = a.compare.empty() ? json() : compare_with_models(a.compare, run.mixture, r, a);
  if (!a.json.empty()) write_estimate_json(run, r, place.automatic, models_json);
  remove_automatic_resume(place);
}

#ifdef RESOS_HAVE_MPI
// --jobs and --snapshots belong to one process; the ranks are the farm's parallelism.
void check_farm_options(const EstimateArgs& a) {
  if (a.jobs > 1) throw std::invalid_argument("--jobs " + std::to_string(a.jobs) + ": not with MPI ranks (each rank packs one fraction at a time); use more ranks");
  if (!a.snapshots.empty()) throw std::invalid_argument("--snapshots: not with MPI ranks (the packings are made on other ranks); run one process");
}

// Under mpirun / srun (docs/cluster.md): one rank runs the estimate as today; with more, rank 0
// farms the packings out and writes everything, the others only pack.
void run_estimate_mpi(const EstimateArgs& a) {
  const farm::MpiSession mpi;
  if (mpi.size() == 1) return run_estimate(a);
  check_farm_options(a);
  if (mpi.rank() == 0) {
    const farm::WorkersReleased release(mpi.size());  // the other ranks stop even if rank 0 fails before the farm starts
    const int ranks = mpi.size();
    return run_estimate(a, [ranks](const auto& psd, const auto& setup, const auto& o, const auto& hooks) { return farm::farm_estimate(psd, setup, o, hooks, ranks); }, ranks);
  }
  const EstimateRun run = load_run(a);
  EstimateOptions o = estimate_options(a, run.threads);
  o.packing.threads = run.threads;
  const InterruptHandler on_signal;
  farm::serve_packings(run.psd, run.setup, o);
  if (interrupt_requested.load()) throw Interrupted("rank " + std::to_string(mpi.rank()) + " interrupted", interrupt_exit_status());
}
#endif

// The estimate command: under an MPI launcher through the farm, else in this process.
void run_estimate_command(const EstimateArgs& a) {
#ifdef RESOS_HAVE_MPI
  if (farm::launched_by_mpi()) return run_estimate_mpi(a);
#else
  if (const char* size = std::getenv("OMPI_COMM_WORLD_SIZE"); size && std::atoi(size) > 1)
    throw std::invalid_argument("estimate: this resos was built without MPI (cmake -DRESOS_MPI=ON); run it without mpirun");
#endif
  run_estimate(a);
}

}  // namespace

void add_setup_command(CLI::App& app) {
  auto args = std::make_shared<SetupArgs>();
  CLI::App* cmd = app.add_subcommand("setup", "dry run: the fractions, their shares, counts, size ratios and boundary windows");
  cmd->add_option("mixture", args->mixture, "mixture file (TOML)")->required();
  add_setup_options(cmd, *args);
  cmd->callback([args] { run_setup(*args); });
}

void add_estimate_command(CLI::App& app) {
  auto args = std::make_shared<EstimateArgs>();
  CLI::App* cmd = app.add_subcommand("estimate", "the RESOS estimate of the packing density (mean ± standard error over repetitions)");
  cmd->add_option("mixture", args->mixture, "mixture file (TOML); default: the built-in example");
  add_setup_options(cmd, *args);
  cmd->add_option("--repeat", args->repeat, "repetitions R (default 1)")->transform(checks::integer(1, 100000));
  cmd->add_option("--seed", args->seed, "seed of samples and packings (default 1)")->transform(checks::seed());
  cmd->add_option("--threads", args->threads, "threads (default: all)")->transform(checks::integer(0, checks::max_threads));
  cmd->add_option("--jobs", args->jobs, "repetitions packed side by side, sharing the threads (default 1; the estimate equals --jobs 1 with --threads threads/jobs)")
      ->transform(checks::integer(1, 4096));
  cmd->add_option("--snapshots", args->snapshots, "write one H5MD snapshot (+ XDMF) per fraction packing into DIR")->check(checks::output_folder());
  cmd->add_option("--resume", args->resume,
                  "keep each finished packing in DIR and reuse what is there (default: .resos-resume/FINGERPRINT, removed once the run completes)")
      ->check(checks::output_folder());
  cmd->add_flag("--no-resume", args->no_resume, "keep no finished packings on disk (an interruption loses them)");
  cmd->add_flag("--no-skip", args->no_skip, "pack every fraction fully (no skip, no abort)");
  cmd->add_option("--skip-bound", args->skip_bound, "lower bound b on local densities for skipping, in (0, 1] (default 0.4; lowered to the smallest local density packed so far)")
      ->check(checks::real(0.0, checks::Bound::open, 1.0, checks::Bound::closed));
  cmd->add_option("--overlap", args->overlap, "largest relative overlap of a valid packing, in (0, 1) (default 1e-4)")
      ->check(checks::real(0.0, checks::Bound::open, 1.0, checks::Bound::open));
  add_device_option(cmd, args->device);
  add_anneal_option(cmd, args->anneal);
  add_contact_law_option(cmd, args->contact_law);
  add_accuracy_option(cmd, args->accuracy);
  cmd->add_option("--compare", args->compare, "print the analytical models beside the estimate; eigen-densities: file | simulate")
      ->check(CLI::IsMember({"file", "simulate"}));
  cmd->add_flag("--quiet", args->quiet, "no setup table or progress lines");
  cmd->callback([args] { run_estimate_command(*args); });
}

}  // namespace resos::app
