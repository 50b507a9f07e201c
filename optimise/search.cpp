#include "optimise/search.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>

namespace resos::optimise {
namespace {

double unit_of(const ShareSpace& space, int steps) { return space.total / steps; }

Shares snapped(Shares s, double unit) {
  for (double& x : s) x = std::round(x / unit) * unit;
  return s;
}

bool evaluated(const std::vector<Evaluation>& done, const Shares& s, double unit) {
  return std::any_of(done.begin(), done.end(), [&](const Evaluation& e) { return distance(e.shares, s) < unit / 2; });
}

std::size_t best_index(const std::vector<Evaluation>& done) {
  std::size_t best = 0;
  for (std::size_t k = 1; k < done.size(); ++k)
    if (done[k].density > done[best].density) best = k;
  return best;
}

// The evaluations nearest the best one that the local surface is fitted to: the surface's terms + 2.
std::vector<SurfacePoint> local_points(const std::vector<Evaluation>& done, int dimension) {
  const Shares& centre = done[best_index(done)].shares;
  std::vector<std::size_t> order(done.size());
  for (std::size_t k = 0; k < order.size(); ++k) order[k] = k;
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return distance(done[a].shares, centre) < distance(done[b].shares, centre); });
  const std::size_t n = std::min(order.size(), static_cast<std::size_t>(surface_terms(dimension) + 2));
  std::vector<SurfacePoint> out;
  for (std::size_t k = 0; k < n; ++k) out.push_back({done[order[k]].shares, done[order[k]].density});
  return out;
}

// The surface's best lattice point within `radius` percent of `centre`.
std::optional<Shares> surface_proposal(const ResponseSurface& surface, const std::vector<Shares>& grid, const Shares& centre, double radius) {
  std::optional<Shares> best;
  double value = -std::numeric_limits<double>::infinity();
  for (const Shares& s : grid)
    if (distance(s, centre) <= radius + 1e-9 && surface(s) > value) value = surface(s), best = s;
  return best;
}

// The evaluations' nuggets from their standard errors (1e-3 where none is known, R = 1).
std::vector<double> evaluation_nuggets(const std::vector<Evaluation>& done) {
  std::vector<double> se;
  for (const Evaluation& e : done) se.push_back(e.standard_error);
  return nuggets(se, 1e-3);
}

// The process fitted to every evaluation, with their nuggets.
std::optional<GaussianProcess> fit_process(const std::vector<Evaluation>& done, double total) {
  const std::vector<double> nugget = evaluation_nuggets(done);
  std::vector<Observation> obs;
  for (std::size_t k = 0; k < done.size(); ++k) obs.push_back({done[k].shares, done[k].density, nugget[k]});
  return fit_gaussian_process(obs, total);
}

// The lattice point not yet evaluated of highest expected improvement over the best posterior
// mean at an evaluation; none once that is below a tenth of the evaluations' typical standard
// error, the root of the median nugget (what is left to gain is below what RESOS's noise resolves).
// Only points within `radius` percent of the best evaluation compete: with 8–16 evaluations the
// process's variance far away (a corner: one size alone) is its prior's, not knowledge.
std::optional<Shares> improvement_proposal(const GaussianProcess& gp, const std::vector<Shares>& grid, const std::vector<Evaluation>& done, double unit, double radius) {
  const Shares& centre = done[best_index(done)].shares;
  double incumbent = -std::numeric_limits<double>::infinity();
  for (const Evaluation& e : done) incumbent = std::max(incumbent, gp(e.shares).mean);
  std::vector<double> nugget = evaluation_nuggets(done);
  std::nth_element(nugget.begin(), nugget.begin() + static_cast<std::ptrdiff_t>(nugget.size() / 2), nugget.end());
  const double floor = 0.1 * std::sqrt(nugget[nugget.size() / 2]);
  std::optional<Shares> best;
  double gain = floor;
  for (const Shares& s : grid) {
    if (distance(s, centre) > radius + 1e-9 || evaluated(done, s, unit)) continue;
    if (const double ei = expected_improvement(gp(s), incumbent); ei > gain) gain = ei, best = s;
  }
  return best;
}

// Whether `s` lies inside the box of `points` (the optimum is not extrapolated).
bool inside_box(const Shares& s, const std::vector<SurfacePoint>& points) {
  for (std::size_t k = 0; k < s.size(); ++k) {
    auto [lo, hi] = std::minmax_element(points.begin(), points.end(), [k](const SurfacePoint& a, const SurfacePoint& b) { return a.shares[k] < b.shares[k]; });
    if (s[k] < lo->shares[k] - 1e-9 || s[k] > hi->shares[k] + 1e-9) return false;
  }
  return true;
}

class Searcher {
 public:
  Searcher(const ShareSpace& space, const Surrogate& surrogate, const Evaluate& evaluate, const SearchOptions& options, SearchResult& result)
      : space_(space), surrogate_(surrogate), evaluate_(evaluate), options_(options), result_(result) {}

  void run() {
    const auto start = std::chrono::steady_clock::now();
    elapsed_ = options_.elapsed ? options_.elapsed : [start] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(); };
    unit_ = unit_of(space_, result_.steps);
    grid_ = lattice(space_, result_.steps);
    delta_ = std::max(unit_, std::round(options_.spread / unit_) * unit_);
    min_delta_ = std::max(unit_, options_.spread / 4);
    queue_ = options_.grid_steps > 0 ? lattice(space_, options_.grid_steps) : first_design(space_, result_.surrogate.optimum, delta_);
    const int most = options_.evaluations > 0 ? options_.evaluations : default_evaluations(space_.dimension());
    for (;;) {
      if (static_cast<int>(result_.evaluations.size()) >= most) return stop("evaluations");
      if (options_.budget_seconds > 0 && elapsed_() >= options_.budget_seconds) return stop("budget");
      std::optional<Shares> next = from_queue();
      if (!next && options_.grid_steps > 0) return stop("grid");
      if (!next) next = options_.method == Method::bayes ? propose_by_improvement() : propose();
      if (!next) return stop("converged");
      Evaluation e = evaluate_(*next);
      e.shares = *next;
      e.cpm = surrogate_(*next);
      e.stage = options_.grid_steps > 0 ? "grid" : stage_;
      result_.evaluations.push_back(e);
      if (options_.on_evaluation) options_.on_evaluation(result_.evaluations.back(), static_cast<int>(result_.evaluations.size()));
    }
  }

 private:
  void stop(const char* why) { result_.stopped = why; }

  std::optional<Shares> from_queue() {
    while (!queue_.empty()) {
      Shares s = queue_.front();
      queue_.erase(queue_.begin());
      if (!evaluated(result_.evaluations, s, unit_)) return s;
    }
    return std::nullopt;
  }

  // The surface's maximum within twice the trust radius of the best evaluation; when that is
  // evaluated already, the radius halves and the pattern around the best is tried at it, down to
  // a quarter of the first spread (finer steps are below what RESOS's noise resolves).
  std::optional<Shares> propose() {
    const Shares centre = result_.evaluations[best_index(result_.evaluations)].shares;
    if (const auto surface = fit_surface(local_points(result_.evaluations, space_.dimension()), space_.total)) {
      const auto s = surface_proposal(*surface, grid_, centre, 2 * delta_);
      if (s && !evaluated(result_.evaluations, *s, unit_)) {
        stage_ = "surface";
        return s;
      }
    }
    for (;;) {
      const double next = std::max(unit_, std::round(delta_ / 2 / unit_) * unit_);
      if (next < min_delta_ - 1e-9 * space_.total || next >= delta_) return std::nullopt;
      delta_ = next;
      queue_ = first_design(space_, centre, delta_);
      stage_ = "refine";
      if (auto s = from_queue()) return s;
    }
  }

  const ShareSpace& space_;
  std::optional<Shares> propose_by_improvement() {
    const auto gp = fit_process(result_.evaluations, space_.total);
    if (!gp) return std::nullopt;
    stage_ = "bayes";
    return improvement_proposal(*gp, grid_, result_.evaluations, unit_, 2 * options_.spread);
  }

  const Surrogate& surrogate_;
  const Evaluate& evaluate_;
  const SearchOptions& options_;
  SearchResult& result_;
  std::function<double()> elapsed_;
  std::vector<Shares> grid_, queue_;
  double unit_ = 1, delta_ = 10, min_delta_ = 2.5;
  std::string stage_ = "design";
};

}  // namespace

int default_evaluations(int dimension) { return surface_terms(dimension) + 5; }

SurrogateScan scan_surrogate(const ShareSpace& space, const Surrogate& surrogate, int steps) {
  const auto t0 = std::chrono::steady_clock::now();
  SurrogateScan scan;
  for (const Shares& s : lattice(space, steps)) scan.points.push_back({s, surrogate(s)});
  for (const SurfacePoint& p : scan.points)
    if (scan.optimum.empty() || p.density > scan.density) scan.optimum = p.shares, scan.density = p.density;
  scan.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return scan;
}

std::vector<Shares> first_design(const ShareSpace& space, const Shares& centre, double delta) {
  const double unit = space.total / 100000;  // snapping to remove rounding only
  std::vector<Shares> out{centre};
  auto add = [&](const Shares& s) {
    if (within_bounds(space, s, 1e-9 * space.total) && std::none_of(out.begin(), out.end(), [&](const Shares& t) { return distance(s, t) < 1e-6 * space.total; }))
      out.push_back(snapped(s, unit));
  };
  for (std::size_t i = 0; i < centre.size(); ++i)
    for (std::size_t j = i + 1; j < centre.size(); ++j)
      for (double sign : {1.0, -1.0}) {
        Shares s = centre;
        s[i] += sign * delta, s[j] -= sign * delta;
        if (!within_bounds(space, s, 1e-9 * space.total)) s = centre, s[i] -= 2 * sign * delta, s[j] += 2 * sign * delta;
        add(s);
      }
  return out;
}

SearchResult search(const ShareSpace& space, const Surrogate& surrogate, const Evaluate& evaluate, const SearchOptions& options) {
  SearchResult result;
  result.steps = options.steps > 0 ? options.steps : lattice_steps(space);
  result.method = options.method;
  result.surrogate = scan_surrogate(space, surrogate, result.steps);
  if (result.surrogate.points.empty()) throw std::invalid_argument("--bounds: no point of the share lattice lies within the bounds");
  Searcher(space, surrogate, evaluate, options, result).run();
  conclude(result, space, surrogate);
  return result;
}

namespace {

// The surface fitted to the evaluations nearest the best one, on the lattice points inside their box.
std::vector<SurfacePoint> surface_region(SearchResult& result, const ShareSpace& space) {
  const std::vector<SurfacePoint> near = local_points(result.evaluations, space.dimension());
  result.surface = fit_surface(near, space.total);
  std::vector<SurfacePoint> region;
  if (result.surface)
    for (const Shares& s : lattice(space, result.steps))
      if (inside_box(s, near)) region.push_back({s, (*result.surface)(s)});
  return region;
}

// The process's mean, fitted to every evaluation, on the lattice points inside their box.
std::vector<SurfacePoint> process_region(SearchResult& result, const ShareSpace& space) {
  result.process = fit_process(result.evaluations, space.total);
  std::vector<SurfacePoint> done, region;
  for (const Evaluation& e : result.evaluations) done.push_back({e.shares, e.density});
  if (result.process)
    for (const Shares& s : lattice(space, result.steps))
      if (inside_box(s, done)) region.push_back({s, (*result.process)(s).mean});
  return region;
}

}  // namespace

const char* to_string(Method method) { return method == Method::bayes ? "bayes" : "surface"; }

Method parse_method(const std::string& name) {
  if (name == "surface") return Method::surface;
  if (name == "bayes") return Method::bayes;
  throw std::invalid_argument("--method " + name + ": give surface or bayes");
}

void conclude(SearchResult& result, const ShareSpace& space, const Surrogate& surrogate) {
  if (result.evaluations.empty()) return;
  const Evaluation& best = result.evaluations[best_index(result.evaluations)];
  std::vector<SurfacePoint> region = result.method == Method::bayes ? process_region(result, space) : surface_region(result, space);
  result.optimum = best.shares, result.density = best.density, result.from_surface = false;
  for (const SurfacePoint& p : region)
    if (!result.from_surface || p.density > result.density) result.optimum = p.shares, result.density = p.density, result.from_surface = true;
  // The best evaluation's SE, floored as the process's nugget is (an SE of R = 2 has one degree
  // of freedom: two repetitions that agree by chance would report a range of one point).
  const double floored = std::sqrt(evaluation_nuggets(result.evaluations)[best_index(result.evaluations)]);
  result.standard_error = std::isfinite(best.standard_error) ? floored
                          : result.surface                  ? result.surface->residual
                          : result.process                  ? std::sqrt((*result.process)(result.optimum).variance)
                                                            : 0.0;
  result.surface_grid = region;
  if (!result.from_surface)
    for (const Evaluation& e : result.evaluations) region.push_back({e.shares, e.density});
  result.range.assign(space.members.size(), ShareRange{std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity()});
  for (const SurfacePoint& p : region)
    if (p.density >= result.density - result.standard_error - 1e-12)
      for (std::size_t k = 0; k < p.shares.size(); ++k)
        result.range[k].lo = std::min(result.range[k].lo, p.shares[k]), result.range[k].hi = std::max(result.range[k].hi, p.shares[k]);
  result.cpm_at_optimum = surrogate(result.optimum);
}

}  // namespace resos::optimise
