#pragma once
// The response surface (docs/optimise.md, "Search"): a quadratic in the shares, fitted by least
// squares to RESOS evaluations near the best one. On the simplex the last member's share is
// determined by the others, so the surface is a full quadratic in the first members − 1 shares.
#include <optional>
#include <vector>

#include "optimise/share_space.hpp"

namespace resos::optimise {

struct SurfacePoint {
  Shares shares;
  double density = 0;
};

struct ResponseSurface {
  std::vector<double> coefficients;  // 1, x_i, then x_i·x_j (i ≤ j); x_i = share_i/total
  double total = 100;
  double residual = 0;               // root mean square of the fit's residuals
  double operator()(const Shares& shares) const;
};

// Coefficients of a quadratic in d = members − 1 variables: (d + 1)(d + 2)/2.
int surface_terms(int dimension);

// The least-squares quadratic through `points` (at least surface_terms of them, spread so that the
// fit is determined: otherwise nullopt).
std::optional<ResponseSurface> fit_surface(const std::vector<SurfacePoint>& points, double total);

}  // namespace resos::optimise
