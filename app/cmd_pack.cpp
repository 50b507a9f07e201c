// resos pack: one direct packing of a sample of the mixture's whole PSD (the systematic sample
// of docs/method.md §3 with one fraction), with JSON and an optional H5MD snapshot.
#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <optional>
#include <random>
#include <string>

#include <nlohmann/json.hpp>

#include "app/commands.hpp"
#include "app/engine_flags.hpp"
#include "app/number_format.hpp"
#include "app/option_checks.hpp"
#include "app/progress_line.hpp"
#include "io/json_file.hpp"
#include "io/mixture_file.hpp"
#include "io/packing_json.hpp"
#include "io/snapshot.hpp"
#include "kernels/packing.hpp"
#include "resos/mixture.hpp"
#include "resos/sampling.hpp"

namespace resos::app {

namespace {

struct PackArgs {
  std::string mixture;
  std::size_t n = 10000;
  std::uint64_t seed = 1;
  int threads = 0;
  std::string json, snapshot;
  bool quiet = false;
  double overlap = 1e-4;
  std::optional<double> density_tolerance, target, initial_density;
  std::string accuracy = "standard";
  std::string device = "cpu";
  std::string anneal = "off";
  std::string contact_law = "weighted";
};

// ξ's offset u in (0, 1] of the systematic sample, from the seed.
double sample_offset(std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  return 1.0 - std::uniform_real_distribution<double>(0.0, 1.0)(rng);
}

kernels::PackingOptions packing_options(const PackArgs& a) {
  kernels::PackingOptions opt;
  opt.seed = a.seed;
  opt.threads = set_thread_count(a.threads);
  kernels::apply_accuracy(opt, parse_accuracy(a.accuracy));
  opt.max_relative_overlap = a.overlap;
  if (a.density_tolerance) opt.density_tolerance = *a.density_tolerance;
  if (a.target) opt.target_density = *a.target;
  if (a.initial_density) opt.initial_density = *a.initial_density;
  opt.device = parse_device(a.device);
  opt.anneal = parse_anneal(a.anneal);
  opt.contact_law = parse_contact_law(a.contact_law);
  return opt;
}

// The sample's extent and its spheres' volume.
struct SampleStats {
  double d_min = 0, d_max = 0, volume = 0;
};

SampleStats sample_stats(const std::vector<double>& d) {
  SampleStats s{d.front(), d.front(), 0.0};
  for (double v : d) {
    s.d_min = std::min(s.d_min, v);
    s.d_max = std::max(s.d_max, v);
    s.volume += std::numbers::pi / 6 * v * v * v;
  }
  return s;
}

void print_packing(const PackArgs& a, const Mixture& mixture, const kernels::Packing& p, const SampleStats& s, double seconds) {
  if (a.quiet) {
    for (const auto& w : p.warnings) std::fprintf(stderr, "resos: warning: %s\n", w.c_str());
    return;
  }
  std::printf("mixture            %s (%s)\n", mixture.name.c_str(), a.mixture.c_str());
  std::printf("spheres            %zu  (d %s – %s %s, size ratio %s)\n", a.n, g(s.d_min).c_str(), g(s.d_max).c_str(), mixture.unit.c_str(),
              g(s.d_max / s.d_min).c_str());
  std::printf("packing density    %.5f%s\n", p.packing_density, p.reached_target ? "  (stopped at the target density)" : "");
  if (p.upper_bound > 0) std::printf("jammed at          %.5f  (densest trial that could not be relaxed)\n", p.upper_bound);
  std::printf("max overlap        %s of R_i + R_j (tolerance %s, independent check)\n", g(p.max_relative_overlap, 3).c_str(), g(a.overlap, 3).c_str());
  std::printf("box edge           %s %s, d_max/L = %.4f\n", g(p.box_length, 6).c_str(), mixture.unit.c_str(), s.d_max / p.box_length);
  std::printf("time               %.2f s (%ld minimiser steps, %ld neighbour-list builds + %ld partial updates, %d threads, %d grid levels)\n",
              seconds, p.steps, p.neighbour_rebuilds, p.neighbour_updates, p.threads, p.grid_levels);
  std::printf("device             %s\n", p.device.c_str());
  if (!p.device_note.empty()) std::printf("                   %s\n", p.device_note.c_str());
  for (const auto& w : p.warnings) std::printf("warning            %s\n", w.c_str());
}

void write_pack_snapshot(const PackArgs& a, const Mixture& mixture, const kernels::Packing& p, const std::vector<double>& d) {
  io::Snapshot snap;
  snap.box_length = p.box_length;
  snap.x = p.x;
  snap.y = p.y;
  snap.z = p.z;
  snap.diameter = d;
  snap.unit = mixture.unit;
  snap.text_parameters = {{"command", "pack"}, {"mixture", a.mixture}, {"mixture_name", mixture.name}};
  snap.number_parameters = {{"seed", static_cast<double>(a.seed)}, {"packing_density", p.packing_density},
                            {"max_relative_overlap", p.max_relative_overlap}, {"n", static_cast<double>(a.n)}};
  io::write_snapshot(a.snapshot, snap);
}

// The protocol's settings (io::to_json(PackingOptions), as in estimate --json) with the preset
// and the target of this packing.
nlohmann::json pack_options_json(const PackArgs& a, const kernels::PackingOptions& opt) {
  nlohmann::json j = io::to_json(opt);
  j["accuracy"] = a.accuracy;
  j["target_density"] = opt.target_density;
  return j;
}

void write_pack_json(const PackArgs& a, const Mixture& mixture, const kernels::PackingOptions& opt, const kernels::Packing& p, const SampleStats& s,
                     double seconds) {
  nlohmann::json j;
  j["command"] = "pack";
  j["mixture"] = a.mixture;
  j["mixture_name"] = mixture.name;
  j["unit"] = mixture.unit;
  j["n"] = a.n;
  j["seed"] = a.seed;
  j["threads"] = p.threads;
  j["packing_density"] = p.packing_density;
  j["upper_bound"] = p.upper_bound;
  j["max_relative_overlap"] = p.max_relative_overlap;
  j["reached_target"] = p.reached_target;
  j["seconds"] = seconds;
  j["packing_seconds"] = p.seconds;
  j["box_length"] = p.box_length;
  j["container_volume"] = p.box_length * p.box_length * p.box_length;
  j["sphere_volume"] = s.volume;
  j["d_min"] = s.d_min;
  j["d_max"] = s.d_max;
  j["size_ratio"] = s.d_max / s.d_min;
  j["dmax_over_l"] = s.d_max / p.box_length;
  j["steps"] = p.steps;
  j["neighbour_rebuilds"] = p.neighbour_rebuilds;
  j["neighbour_updates"] = p.neighbour_updates;
  j["grid_levels"] = p.grid_levels;
  j["device"] = p.device;
  j["device_requested"] = a.device;
  j["device_note"] = p.device_note;
  j["num_devices"] = p.num_devices;
  j["ran_on_initial_device"] = p.ran_on_initial_device;
  j["warnings"] = p.warnings;
  j["options"] = pack_options_json(a, opt);
  j["annealed"] = p.annealed;
  j["polydispersity"] = p.polydispersity;
  if (!a.snapshot.empty()) j["snapshot"] = a.snapshot;
  io::write_json_atomically(a.json, j);
}

void run_pack(const PackArgs& a) {
  const auto t0 = std::chrono::steady_clock::now();
  const Mixture mixture = io::read_mixture_file(a.mixture);
  const NumberDistribution psd = number_distribution(mixture);
  const std::vector<double> d = systematic_sample(psd, 0.0, 1.0, a.n, sample_offset(a.seed));
  kernels::PackingOptions opt = packing_options(a);
  ProgressLine line(a.quiet);
  if (line.enabled()) opt.progress = [&](const kernels::PackingProgress& p) { line.show("pack: ", p); };
  const kernels::Packing p = kernels::pack(d, opt);
  line.clear();
  const SampleStats stats = sample_stats(d);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  print_packing(a, mixture, p, stats, seconds);
  if (!a.snapshot.empty()) write_pack_snapshot(a, mixture, p, d);
  if (!a.json.empty()) write_pack_json(a, mixture, opt, p, stats, seconds);
}

// --snapshot FILE: neither FILE nor its FILE.xdmf sidecar may be something other than a file.
CLI::Validator snapshot_file() {
  return CLI::Validator(
      [](std::string& text) -> std::string {
        for (const std::string& path : {text, io::xdmf_path(text).string()}) {
          std::string copy = path;
          if (std::string problem = checks::output_file()(copy); !problem.empty()) return problem;
        }
        return {};
      },
      "FILE");
}

}  // namespace

void add_pack_command(CLI::App& app) {
  using checks::Bound;
  auto args = std::make_shared<PackArgs>();
  CLI::App* cmd = app.add_subcommand("pack", "one direct packing of a sample of the whole PSD");
  cmd->add_option("mixture", args->mixture, "mixture file (TOML, docs/mixture-format.md); default: the built-in example")
      ->check(CLI::ExistingFile);
  cmd->add_option("--n", args->n, "number of spheres (default 10000)")->transform(checks::integer(2, 100'000'000));
  cmd->add_option("--seed", args->seed, "random seed (default 1)")->transform(checks::seed());
  cmd->add_option("--threads", args->threads, "threads (default: all cores)")->transform(checks::integer(0, checks::max_threads));
  cmd->add_option("--json", args->json, "write the result as JSON to FILE")->check(checks::output_file());
  cmd->add_option("--snapshot", args->snapshot, "write an H5MD snapshot FILE.h5 (+ FILE.xdmf for ParaView)")->check(snapshot_file());
  cmd->add_option("--overlap", args->overlap, "validity: largest relative overlap allowed (default 1e-4)")
      ->check(checks::real(1e-12, Bound::closed, 0.1, Bound::closed));
  cmd->add_option("--density-tolerance", args->density_tolerance, "bisection gap on the density, relative (default by accuracy)")
      ->check(checks::real(1e-9, Bound::closed, 0.1, Bound::closed));
  add_accuracy_option(cmd, args->accuracy);
  cmd->add_option("--target", args->target, "stop at the first valid state with this packing density")->check(checks::real(0.0, Bound::closed, 1.0, Bound::closed));
  cmd->add_option("--initial-density", args->initial_density, "packing density of the random start that is quenched (default 0.70)")
      ->check(checks::real(0.3, Bound::closed, 1.5, Bound::closed));
  add_anneal_option(cmd, args->anneal);
  add_contact_law_option(cmd, args->contact_law);
  add_device_option(cmd, args->device);
  cmd->add_flag("--quiet", args->quiet, "print nothing but errors and warnings");
  cmd->callback([args] {
    if (args->mixture.empty()) args->mixture = default_mixture_path();
    run_pack(*args);
  });
}

}  // namespace resos::app
