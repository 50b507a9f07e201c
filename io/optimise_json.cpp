#include "io/optimise_json.hpp"

#include <cmath>

#include "io/optimise_store.hpp"

namespace resos::io {
namespace {

using json = nlohmann::json;

json number_or_null(double x) { return std::isfinite(x) ? json(x) : json(nullptr); }

json points_json(const std::vector<optimise::SurfacePoint>& points) {
  json out = json::array();
  for (const auto& p : points) out.push_back({{"shares", p.shares}, {"density", p.density}});
  return out;
}

json space_json(const optimise::ShareSpace& space, const Mixture& mixture) {
  json members = json::array(), fixed = json::object();
  for (const auto& m : space.members) {
    json names = json::array();
    for (int c : m.components) names.push_back(mixture.components[static_cast<std::size_t>(c)].name);
    members.push_back({{"name", m.name}, {"components", names}, {"ratio", m.ratio}, {"bounds", {m.bounds.lo, m.bounds.hi}}});
  }
  for (std::size_t c = 0; c < space.fixed.size(); ++c)
    if (space.fixed[c] > 0) fixed[mixture.components[c].name] = space.fixed[c];
  return {{"members", members}, {"total", space.total}, {"fixed", fixed}, {"dimension", space.dimension()}};
}

json optimum_json(const optimise::SearchResult& r, const optimise::ShareSpace& space, const Mixture& mixture) {
  json range = json::array(), components = json::object();
  for (std::size_t k = 0; k < r.range.size(); ++k) range.push_back({{"member", space.members[k].name}, {"lo", r.range[k].lo}, {"hi", r.range[k].hi}});
  const Mixture best = optimise::with_shares(mixture, space, r.optimum);
  for (const Component& c : best.components) components[c.name] = c.share;
  const optimise::Evaluation* top = &r.evaluations.front();  // the best estimate, beside the surface's optimum
  for (const auto& e : r.evaluations)
    if (e.density > top->density) top = &e;
  return {{"shares", r.optimum},
          {"density", r.density},
          {"standard_error", number_or_null(r.standard_error)},
          {"from_surface", r.from_surface},
          {"range", range},
          {"cpm", number_or_null(r.cpm_at_optimum)},
          {"component_shares", components},
          {"best_evaluation", {{"shares", top->shares}, {"density", top->density}, {"standard_error", number_or_null(top->standard_error)}}}};
}

}  // namespace

json to_json(const optimise::SearchResult& r, const optimise::ShareSpace& space, const Mixture& mixture, std::size_t points_limit) {
  json evaluations = json::array();
  for (const auto& e : r.evaluations) evaluations.push_back(to_json(e));
  json surrogate = {{"model", "CPM"},
                    {"compaction_index", "inf"},
                    {"optimum", {{"shares", r.surrogate.optimum}, {"density", r.surrogate.density}}},
                    {"seconds", r.surrogate.seconds},
                    {"points", r.surrogate.points.size() <= points_limit ? points_json(r.surrogate.points) : json::array()}};
  json surface = nullptr;
  if (r.surface)
    surface = {{"coefficients", r.surface->coefficients}, {"residual", r.surface->residual}, {"points", points_json(r.surface_grid)}};
  json out = space_json(space, mixture);
  out["lattice_steps"] = r.steps;
  out["method"] = optimise::to_string(r.method);
  out["surrogate"] = surrogate;
  out["evaluations"] = evaluations;
  out["surface"] = surface;
  out["gaussian_process"] = nullptr;
  if (r.process)
    out["gaussian_process"] = {{"kernel", "matern52"},
                               {"length_scale", r.process->length_scale},
                               {"signal_sd", std::sqrt(r.process->signal_variance)},
                               {"prior_mean", r.process->prior_mean},
                               {"points", points_json(r.surface_grid)}};
  out["optimum"] = r.evaluations.empty() ? json(nullptr) : optimum_json(r, space, mixture);
  out["stopped"] = r.stopped;
  return out;
}

}  // namespace resos::io
