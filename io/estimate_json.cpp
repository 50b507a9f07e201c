#include "io/estimate_json.hpp"

#include <cmath>
#include <map>

#include "io/farm_json.hpp"
#include "io/packing_json.hpp"
#include "io/resume_store.hpp"

namespace resos::io {
namespace {

using json = nlohmann::json;

json number_or_null(double x) { return std::isfinite(x) ? json(x) : json(nullptr); }

json setup_fraction_json(const FractionSetup& f) {
  return {{"index", f.index},
          {"lower", f.lower},
          {"upper", f.upper},
          {"p", f.p},
          {"empty", f.empty},
          {"merged", f.merged},
          {"last", f.last},
          {"n", f.n},
          {"boundary_ratio", number_or_null(f.boundary_ratio)},
          {"window_upper", f.window_upper},
          {"cdf_lower", f.cdf_lower},
          {"cdf_upper", f.cdf_upper},
          {"active_share", f.active_share},
          {"expected_active", f.expected_active},
          {"expected_boundary", f.expected_boundary},
          {"d_min", f.d_min},
          {"d_max", f.d_max},
          {"d_min_active", f.d_min_active},
          {"d_max_active", f.d_max_active},
          {"size_ratio", f.size_ratio},
          {"expected_box_length", f.expected_box_length},
          {"expected_dmax_over_l", f.expected_dmax_over_l},
          {"over_limit", f.over_limit}};
}

// The fraction's setup beside what its packing gave.
json fraction_json(const FractionOutcome& o, const FractionSetup& f) {
  return {{"repetition", o.repetition},
          {"fraction", o.fraction},
          {"lower", f.lower},
          {"upper", f.upper},
          {"d_min", f.d_min_active},
          {"d_max", f.d_max_active},
          {"p", o.p},
          {"active", o.active},
          {"boundary", o.boundary},
          {"weight", o.weight},
          {"v_active", o.v_active},
          {"v_boundary", o.v_boundary},
          {"volume", o.volume},
          {"threshold", o.threshold},
          {"target_density", o.target_density},
          {"container_volume", number_or_null(o.container_volume)},
          {"container_plus", number_or_null(o.container_plus)},
          {"container", o.container},
          {"local_density", number_or_null(o.local_density)},
          {"partial_estimate", o.partial_estimate},
          {"branch", to_string(o.branch)},
          {"status", to_string(o.status)},
          {"seconds", o.seconds},
          {"resumed", o.resumed},
          {"packing_density", number_or_null(o.packing_density)},
          {"box_length", number_or_null(o.box_length)},
          {"dmax_over_l", number_or_null(o.dmax_over_l)},
          {"expected_dmax_over_l", f.expected_dmax_over_l},
          {"boundary_ratio", number_or_null(f.boundary_ratio)},
          {"window_upper", f.window_upper},
          {"sample_d_min", o.sample_d_min},
          {"sample_d_max", o.sample_d_max},
          {"max_relative_overlap", number_or_null(o.max_relative_overlap)},
          {"offset", o.offset},
          {"packing_seed", o.packing_seed},
          {"steps", o.steps},
          {"annealed", o.annealed},
          {"device", o.device},
          {"warnings", o.warnings}};
}

json summary_json(const FractionSummary& s) {
  return {{"fraction", s.fraction},
          {"packed", s.packed},
          {"aborted", s.aborted},
          {"skipped", s.skipped},
          {"controlling", s.controlling},
          {"local_density_mean", number_or_null(s.local_density_mean)},
          {"local_density_stderr", number_or_null(s.local_density_stderr)},
          {"partial_estimate_mean", number_or_null(s.partial_estimate_mean)},
          {"partial_estimate_stderr", number_or_null(s.partial_estimate_stderr)},
          {"seconds", s.seconds}};
}

json packing_json(const kernels::PackingOptions& k) {
  json packing = to_json(k);
  packing["threads"] = k.threads;
  packing["device"] = k.device == kernels::Device::cpu ? "cpu" : k.device == kernels::Device::gpu ? "gpu" : "auto";
  return packing;
}

}  // namespace

json to_json(const Setup& s) {
  json fractions = json::array();
  for (const auto& f : s.fraction) fractions.push_back(setup_fraction_json(f));
  return {{"mode", s.mode},
          {"n", s.n},
          {"fractions", s.fractions},
          {"fractions_effective", s.effective},
          {"active_share", s.active_share},
          {"beta", s.beta},
          {"beta_effective", s.beta_effective},
          {"largest_diameter", s.largest},
          {"largest_probability", s.largest_probability},
          {"dmax_over_l_limit", s.dmax_over_l_limit},
          {"density_guess", s.density_guess},
          {"box_target", s.box_target > 0 ? json(s.box_target) : json(nullptr)},
          {"sphere_budget", s.box_target > 0 ? json(s.sphere_budget) : json(nullptr)},
          {"spheres", s.spheres()},
          {"boundary_ratio", s.boundary_ratio ? number_or_null(*s.boundary_ratio) : json(nullptr)},
          {"no_boundary", s.no_boundary},
          {"notes", s.notes},
          {"fraction", fractions}};
}

json to_json(const EstimateResult& r) {
  std::map<int, const FractionSetup*> setup_of;
  for (const auto& f : r.setup.fraction) setup_of[f.index] = &f;
  json fractions = json::array(), repetitions = json::array(), per_rep = json::array(), summary = json::array();
  for (const auto& rep : r.repetitions) {
    per_rep.push_back(rep.estimate);
    repetitions.push_back({{"repetition", rep.repetition}, {"estimate", rep.estimate}, {"seconds", rep.seconds}});
    for (const auto& o : rep.fractions) fractions.push_back(fraction_json(o, *setup_of.at(o.fraction)));
  }
  for (const auto& s : r.fractions) summary.push_back(summary_json(s));
  json j = {{"estimate", {{"mean", r.mean}, {"stderr", number_or_null(r.standard_error)}, {"repetitions", per_rep}}},
          {"fractions_effective", r.setup.effective},
          {"fractions_total", r.setup.fractions},
          {"seconds", r.seconds},
          {"seconds_packing", r.packing_seconds},
          {"seconds_saved", r.seconds_saved},
          {"counts", {{"packed", r.packed}, {"aborted", r.aborted}, {"skipped", r.skipped}, {"resumed", r.resumed}}},
          {"n", r.setup.n},
          {"seed", r.options.seed},
          {"repetitions_count", r.options.repetitions},
          {"jobs", r.options.jobs},
          {"skip", r.options.skip},
          {"skip_bound", r.options.skip_bound},
          {"no_boundary", r.setup.no_boundary},
          {"packing", packing_json(r.options.packing)},
          {"fingerprint", fingerprint(resume_inputs(r.distribution, r.setup, r.options))},
          {"notes", r.notes},
          {"resume_dir", r.resume_dir},
          {"setup", to_json(r.setup)},
          {"repetitions", repetitions},
          {"fraction_summary", summary},
          {"fractions", fractions}};
  if (r.farm) j["mpi"] = to_json(*r.farm);  // only from the MPI task farm: the one-process JSON is unchanged
  return j;
}

}  // namespace resos::io
