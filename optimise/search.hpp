#pragma once
// The search for the densest shares (docs/optimise.md, "Search"): the CPM surrogate is scanned on
// a fine lattice of the share space and places the first RESOS candidates around its optimum;
// then a quadratic response surface, fitted to the evaluations nearest the best one, proposes the
// next candidate within a trust region, which halves when the proposal is already evaluated. The
// search stops when the region would fall below a quarter of the first spread (or the lattice
// step), after K evaluations, or when the time budget is spent. With Method::bayes a Gaussian
// process fitted to all the evaluations proposes instead, by expected improvement. Evaluations and
// the surrogate are plain functions, so tests use fakes.
#include <functional>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "optimise/gaussian_process.hpp"
#include "optimise/response_surface.hpp"
#include "optimise/share_space.hpp"

namespace resos::optimise {

inline constexpr double no_value = std::numeric_limits<double>::quiet_NaN();

// One RESOS estimate of a candidate.
struct Evaluation {
  Shares shares;
  double density = 0;                     // the estimate's mean over R repetitions
  double standard_error = no_value;       // s/√R (NaN for R = 1)
  double cpm = no_value;                  // the surrogate at the same shares
  double seconds = 0;                     // the estimate's wall time (as recorded when resumed)
  bool resumed = false;                   // read back from the resume directory
  std::string key;                        // the estimate's fingerprint: names its record
  std::string stage;                      // design | surface | refine | bayes | grid
};

// How the candidates after the first design are proposed and the optimum concluded: the local
// quadratic with its trust region, or a Gaussian process with expected improvement.
enum class Method { surface, bayes };
const char* to_string(Method method);
Method parse_method(const std::string& name);  // "surface" | "bayes"; else std::invalid_argument naming --method

using Evaluate = std::function<Evaluation(const Shares&)>;  // fills density … key
using Surrogate = std::function<double(const Shares&)>;

struct SearchOptions {
  int evaluations = 0;                    // most RESOS evaluations; 0: default_evaluations
  double budget_seconds = 0;              // 0: none; else no evaluation starts once it is spent
  double spread = 10;                     // percent: the first design's distance from CPM's optimum
  int steps = 0;                          // lattice steps of the space (0: lattice_steps)
  int grid_steps = 0;                     // > 0: evaluate the lattice of total/grid_steps instead
  Method method = Method::surface;
  std::function<double()> elapsed;        // seconds since the start (empty: a steady clock)
  std::function<void(const Evaluation&, int index)> on_evaluation;  // after each one
};

struct SurrogateScan {
  std::vector<SurfacePoint> points;       // the surrogate on the lattice
  Shares optimum;
  double density = 0;
  double seconds = 0;
};

struct ShareRange {
  double lo = 0, hi = 0;
};

struct SearchResult {
  SurrogateScan surrogate;
  Method method = Method::surface;
  std::vector<Evaluation> evaluations;    // in the order evaluated
  std::optional<ResponseSurface> surface; // fitted to the evaluations nearest the best
  std::optional<GaussianProcess> process; // Method::bayes: fitted to every evaluation
  std::vector<SurfacePoint> surface_grid; // the surface (or the process's mean) on the lattice points it covers
  Shares optimum;
  double density = 0;                     // RESOS at the optimum (the surface's value, or the best estimate)
  double standard_error = no_value;       // of the best evaluation (else the surface's residual)
  bool from_surface = false;              // the optimum is the surface's (or the process's) maximum
  std::vector<ShareRange> range;          // per member: the shares whose density lies within one
                                          // standard error of the optimum's
  double cpm_at_optimum = no_value;
  std::string stopped;                    // converged | evaluations | budget | grid
  int steps = 0;                          // the lattice in use
};

// K for a space of this dimension when none is given: the surface's terms + 5.
int default_evaluations(int dimension);

SurrogateScan scan_surrogate(const ShareSpace& space, const Surrogate& surrogate, int steps);

// The first candidates: CPM's optimum and, for each pair of members, the points `delta` percent
// away in both directions (twice as far on the other side where one leaves the bounds).
std::vector<Shares> first_design(const ShareSpace& space, const Shares& centre, double delta);

SearchResult search(const ShareSpace& space, const Surrogate& surrogate, const Evaluate& evaluate, const SearchOptions& options);

// The optimum, its uncertainty and the surface from the evaluations (called by search; exposed
// for tests and for rereading a finished run).
void conclude(SearchResult& result, const ShareSpace& space, const Surrogate& surrogate);

}  // namespace resos::optimise
