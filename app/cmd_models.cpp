// resos models MIXTURE.toml: the analytical packing models side by side (docs/models.md,
// docs/cli.md). Eigen-densities from the mixture file, or simulated by the engine.
#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <memory>
#include <stdexcept>
#include <string>

#include <nlohmann/json.hpp>

#include "app/commands.hpp"
#include "app/option_checks.hpp"
#include "io/json_file.hpp"
#include "io/mixture_file.hpp"
#include "models/eigen_density.hpp"
#include "models/models.hpp"
#include "models/models_json.hpp"
#include "resos/mixture.hpp"

namespace resos::app {

namespace {

struct ModelsArgs {
  std::string mixture;
  std::string compaction_index = "9";
  std::string eigen = "file";
  std::string eigen_cache;
  std::string json;
  int n = 10000;
  std::uint64_t seed = 1;
  int threads = 0;
  bool quiet = false;
};

// "9", "4.1", "inf" / "infinity" (any case) → K; anything else, or K ≤ 0, is an error.
double parse_compaction_index(const std::string& text) {
  std::string t = text;
  std::transform(t.begin(), t.end(), t.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (t == "inf" || t == "infinity" || t == "+inf" || t == "\xe2\x88\x9e") return std::numeric_limits<double>::infinity();
  std::size_t used = 0;
  double k = 0;
  try {
    k = std::stod(t, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != t.size() || !std::isfinite(k) || !(k > 0.0))
    throw std::invalid_argument("--K " + text + ": the compaction index must be a positive number or inf");
  return k;
}

// With eigen-densities from the file, every class needs one: name the first component that
// lacks it, with its line, and say how to fix it.
void require_file_eigen_densities(const Mixture& mixture, const std::vector<SizeClass>& sizes) {
  for (const SizeClass& s : sizes) {
    if (s.eigen_density) continue;
    const int c = s.component;
    const Component& comp = mixture.components.at(static_cast<std::size_t>(c));
    int missing = 0;
    for (const SizeClass& t : sizes) missing += (t.component == c && !t.eigen_density) ? 1 : 0;
    const bool discrete = comp.psd.law == PsdLaw::discrete;
    throw io::InputError(mixture.source, comp.line, "component[" + std::to_string(c + 1) + "].eigen_density",
                         "component \"" + comp.name + "\" (" + to_string(comp.psd.law) + ", " + std::to_string(missing) +
                             " class" + (missing == 1 ? "" : "es") + ") has no eigen-density for the analytical models: give " +
                             (discrete ? "eigen_density or psd.eigen_densities" : "eigen_density") +
                             ", or use --eigen simulate");
  }
}

// Eigen-densities simulated by the engine, one packing per distinct class shape.
std::unique_ptr<models::EigenDensitySimulator> simulate(const ModelsArgs& a, std::vector<models::ModelClass>& classes) {
  models::EigenSimulationOptions so;
  so.n = a.n;
  so.seed = a.seed;
  so.threads = a.threads;
  so.cache_dir = a.eigen_cache;
  if (!a.quiet) so.log = [](const std::string& line) { std::fprintf(stderr, "%s\n", line.c_str()); };
  auto simulator = std::make_unique<models::EigenDensitySimulator>(so);
  models::simulate_eigen_densities(classes, *simulator, /*replace_all=*/true);
  return simulator;
}

// served: the model classes the simulations gave eigen-densities to.
void print_models(const ModelsArgs& a, const Mixture& mixture, const std::string& path, const models::ModelResults& results, double K,
                  const models::EigenDensitySimulator* simulator, std::size_t served) {
  std::printf("%s (%s): %zu model class%s from %zu component%s, eigen-densities %s\n", mixture.name.c_str(), path.c_str(),
              results.classes.size(), results.classes.size() == 1 ? "" : "es", mixture.components.size(),
              mixture.components.size() == 1 ? "" : "s",
              simulator ? "simulated by the engine (frictionless, periodic)" : "from the mixture file");
  std::fputs(models::format_models_table(results, mixture.unit).c_str(), stdout);
  if (simulator) {
    const int from_disk = static_cast<int>(simulator->results().size()) - simulator->packings();
    std::printf("  eigen-density simulations: %d packing%s of N = %d (seed %llu), %d from the disk cache,", simulator->packings(),
                simulator->packings() == 1 ? "" : "s", a.n, static_cast<unsigned long long>(a.seed), from_disk);
    std::printf(" served %zu classes (periodic packings have no length scale: one per distinct lower/upper ratio)\n", served);
  }
  if (simulator && std::isfinite(K))
    std::printf("  note: simulated eigen-densities are jammed frictionless packings, not poured or vibrated ones;\n"
                "        compare them with the CPM at K = inf (--K inf), as the original RESOS study did\n");
}

nlohmann::json simulation_json(const ModelsArgs& a, const models::EigenDensitySimulator& simulator) {
  nlohmann::json sims = nlohmann::json::array();
  for (const auto& [key, s] : simulator.results())
    sims.push_back({{"key", key},
                    {"size_ratio", s.size_ratio},
                    {"packing_density", s.packing_density},
                    {"n", s.n},
                    {"seed", s.seed},
                    {"max_relative_overlap", s.max_relative_overlap},
                    {"seconds", s.seconds},
                    {"source", s.source},
                    {"cache_file", s.cache_file}});
  return {{"n", a.n}, {"seed", a.seed}, {"packings", simulator.packings()}, {"runs", sims}};
}

void write_models_json(const ModelsArgs& a, const Mixture& mixture, const std::string& path, const models::ModelResults& results,
                       const models::EigenDensitySimulator* simulator, double seconds, int threads) {
  nlohmann::json j = models::to_json(results);
  j["mixture"] = mixture.name;
  j["source"] = path;
  j["unit"] = mixture.unit;
  j["eigen_source"] = simulator ? "simulate" : "file";
  j["seconds"] = seconds;
  j["threads"] = threads;
  for (nlohmann::json& c : j["classes"]) {  // names beside the 0-based component indices
    nlohmann::json names = nlohmann::json::array();
    for (int k : c["components"]) names.push_back(mixture.components.at(static_cast<std::size_t>(k)).name);
    c["component_names"] = names;
  }
  if (simulator) j["eigen_simulation"] = simulation_json(a, *simulator);
  io::write_json_atomically(a.json, j);
}

void run_models(const ModelsArgs& a) {
  const auto t0 = std::chrono::steady_clock::now();
  const double K = parse_compaction_index(a.compaction_index);
  const int threads = set_thread_count(a.threads);
  const std::string path = a.mixture.empty() ? std::string(default_mixture_path()) : a.mixture;
  const Mixture mixture = io::read_mixture_file(path);
  const std::vector<SizeClass> sizes = size_classes(mixture);
  const bool simulated = a.eigen == "simulate";
  if (!simulated) require_file_eigen_densities(mixture, sizes);
  std::vector<models::ModelClass> classes = models::model_classes(sizes);
  const std::unique_ptr<models::EigenDensitySimulator> simulator = simulated ? simulate(a, classes) : nullptr;
  models::ModelOptions mo;
  mo.compaction_index = K;
  const models::ModelResults results = models::evaluate_models(classes, mo);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  print_models(a, mixture, path, results, K, simulator.get(), classes.size());
  if (!a.json.empty()) write_models_json(a, mixture, path, results, simulator.get(), seconds, threads);
}

// --K at parse time, with parse_compaction_index's message.
CLI::Validator compaction_index_check() {
  return CLI::Validator(
      [](std::string& text) -> std::string {
        try {
          (void)parse_compaction_index(text);
        } catch (const std::invalid_argument& e) {
          const std::string what = e.what();
          return what.substr(what.find(' ') + 1);  // CLI11 names the option
        }
        return {};
      },
      "NUMBER or inf");
}

}  // namespace

void add_models_command(CLI::App& app) {
  auto args = std::make_shared<ModelsArgs>();
  CLI::App* cmd = app.add_subcommand("models", "analytical packing models (CPM, LPDM, LMPM, Toufar) side by side");
  cmd->add_option("mixture", args->mixture, "mixture file (TOML); default: the built-in example");
  cmd->add_option("--K", args->compaction_index,
                  "CPM compaction index: 4.1 simple pouring, 9 vibration + compression (default), inf: virtual packing density")
      ->check(compaction_index_check());
  cmd->add_option("--eigen", args->eigen,
                  "eigen-densities: file (from the mixture file, default) or simulate (one engine packing per distinct class shape)")
      ->check(CLI::IsMember({"file", "simulate"}));
  cmd->add_option("--eigen-cache", args->eigen_cache, "folder that keeps simulated eigen-densities between runs")->check(checks::output_folder());
  cmd->add_option("--json", args->json, "write the results as JSON to FILE")->check(checks::output_file());
  cmd->add_option("--n", args->n, "spheres per eigen-density simulation (default 10000)")->transform(checks::integer(2, 100'000'000));
  cmd->add_option("--seed", args->seed, "seed of the eigen-density simulations (default 1)")->transform(checks::seed());
  cmd->add_option("--threads", args->threads, "threads (default: all)")->transform(checks::integer(0, checks::max_threads));
  cmd->add_flag("--quiet", args->quiet, "no progress lines");
  cmd->callback([args] { run_models(*args); });
}

}  // namespace resos::app
