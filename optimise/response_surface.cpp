#include "optimise/response_surface.hpp"

#include <cmath>

// GCC 12 reports a false -Wmaybe-uninitialized inside Eigen's AVX-512 reductions (as models/models.cpp).
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
#include <Eigen/Dense>

namespace resos::optimise {
namespace {

// The quadratic's terms at a point: 1, x_i, x_i·x_j (i ≤ j) over the first d shares.
std::vector<double> terms(const Shares& shares, double total) {
  const std::size_t d = shares.size() - 1;
  std::vector<double> t{1.0};
  for (std::size_t i = 0; i < d; ++i) t.push_back(shares[i] / total);
  for (std::size_t i = 0; i < d; ++i)
    for (std::size_t j = i; j < d; ++j) t.push_back(shares[i] / total * (shares[j] / total));
  return t;
}

}  // namespace

int surface_terms(int dimension) { return (dimension + 1) * (dimension + 2) / 2; }

double ResponseSurface::operator()(const Shares& shares) const {
  const std::vector<double> t = terms(shares, total);
  double y = 0;
  for (std::size_t k = 0; k < t.size(); ++k) y += coefficients[k] * t[k];
  return y;
}

std::optional<ResponseSurface> fit_surface(const std::vector<SurfacePoint>& points, double total) {
  if (points.empty()) return std::nullopt;
  const int p = surface_terms(static_cast<int>(points[0].shares.size()) - 1);
  const auto n = static_cast<Eigen::Index>(points.size());
  if (n < p) return std::nullopt;
  Eigen::MatrixXd a(n, p);
  Eigen::VectorXd y(n);
  for (Eigen::Index r = 0; r < n; ++r) {
    const std::vector<double> t = terms(points[static_cast<std::size_t>(r)].shares, total);
    for (Eigen::Index c = 0; c < p; ++c) a(r, c) = t[static_cast<std::size_t>(c)];
    y(r) = points[static_cast<std::size_t>(r)].density;
  }
  Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(a);
  qr.setThreshold(1e-10);
  if (qr.rank() < p) return std::nullopt;  // the points do not determine every coefficient
  const Eigen::VectorXd c = qr.solve(y);
  ResponseSurface s;
  s.coefficients.assign(c.data(), c.data() + c.size());
  s.total = total;
  double squares = 0;
  for (const SurfacePoint& q : points) squares += (s(q.shares) - q.density) * (s(q.shares) - q.density);
  s.residual = std::sqrt(squares / static_cast<double>(n));
  return s;
}

}  // namespace resos::optimise
