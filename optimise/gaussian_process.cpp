#include "optimise/gaussian_process.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

// GCC 12 reports a false -Wmaybe-uninitialized inside Eigen's AVX-512 reductions (as models/models.cpp).
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
#include <Eigen/Dense>

namespace resos::optimise {
namespace {

double euclidean(const Shares& a, const Shares& b, double total) {
  double d = 0;
  for (std::size_t k = 0; k < a.size(); ++k) d += (a[k] - b[k]) * (a[k] - b[k]);
  return std::sqrt(d) / total;
}

double matern52(double r, double length_scale, double variance) {
  const double u = std::sqrt(5.0) * r / length_scale;
  return variance * (1 + u + u * u / 3) * std::exp(-u);
}

// The process for one choice of hyperparameters: its Cholesky factor, weights and likelihood.
std::optional<GaussianProcess> condition(GaussianProcess gp, const std::vector<Observation>& obs, Eigen::MatrixXd& l, Eigen::VectorXd& w) {
  const auto n = static_cast<Eigen::Index>(obs.size());
  Eigen::MatrixXd k(n, n);
  Eigen::VectorXd y(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    for (Eigen::Index j = 0; j < n; ++j)
      k(i, j) = matern52(euclidean(obs[static_cast<std::size_t>(i)].shares, obs[static_cast<std::size_t>(j)].shares, gp.total), gp.length_scale, gp.signal_variance);
    k(i, i) += obs[static_cast<std::size_t>(i)].noise_variance + 1e-10 * gp.signal_variance;
    y(i) = obs[static_cast<std::size_t>(i)].density - gp.prior_mean;
  }
  const Eigen::LLT<Eigen::MatrixXd> llt(k);
  if (llt.info() != Eigen::Success) return std::nullopt;
  l = llt.matrixL();
  w = llt.solve(y);
  gp.log_likelihood = -0.5 * y.dot(w) - l.diagonal().array().log().sum() - 0.5 * static_cast<double>(n) * std::log(2 * std::numbers::pi);
  return gp;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? std::numeric_limits<double>::quiet_NaN() : v.size() % 2 ? v[v.size() / 2] : (v[v.size() / 2 - 1] + v[v.size() / 2]) / 2;
}

}  // namespace

double GaussianProcess::covariance(const Shares& a, const Shares& b) const { return matern52(euclidean(a, b, total), length_scale, signal_variance); }

Posterior GaussianProcess::operator()(const Shares& shares) const {
  const std::size_t n = points_.size();
  std::vector<double> k(n), v(n);
  Posterior p{prior_mean, signal_variance};
  for (std::size_t i = 0; i < n; ++i) k[i] = covariance(shares, points_[i]), p.mean += k[i] * weights_[i];
  for (std::size_t i = 0; i < n; ++i) {  // v = L⁻¹ k: the variance the observations explain is |v|²
    double s = k[i];
    for (std::size_t j = 0; j < i; ++j) s -= cholesky_[i * n + j] * v[j];
    v[i] = s / cholesky_[i * n + i];
    p.variance -= v[i] * v[i];
  }
  p.variance = std::max(p.variance, 0.0);
  return p;
}

std::optional<GaussianProcess> fit_gaussian_process(const std::vector<Observation>& observations, double total) {
  if (observations.empty()) return std::nullopt;
  double mean = 0, spread = 0;
  for (const Observation& o : observations) mean += o.density / static_cast<double>(observations.size());
  for (const Observation& o : observations) spread += (o.density - mean) * (o.density - mean) / static_cast<double>(observations.size());
  spread = std::max(std::sqrt(spread), 1e-4);
  std::optional<GaussianProcess> best;
  Eigen::MatrixXd l, best_l;
  Eigen::VectorXd w, best_w;
  for (double length : {0.03, 0.05, 0.08, 0.12, 0.2, 0.3, 0.5, 0.8})
    for (double scale : {0.25, 0.5, 1.0, 2.0, 4.0}) {
      GaussianProcess gp;
      gp.length_scale = length, gp.signal_variance = scale * scale * spread * spread, gp.prior_mean = mean, gp.total = total;
      const auto c = condition(gp, observations, l, w);
      if (c && (!best || c->log_likelihood > best->log_likelihood)) best = c, best_l = l, best_w = w;
    }
  if (!best) return std::nullopt;
  const std::size_t n = observations.size();
  for (const Observation& o : observations) best->points_.push_back(o.shares);
  best->weights_.assign(best_w.data(), best_w.data() + n);
  best->cholesky_.resize(n * n);
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t j = 0; j < n; ++j) best->cholesky_[i * n + j] = best_l(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j));
  return best;
}

std::vector<double> nuggets(const std::vector<double>& se, double fallback) {
  std::vector<double> known;
  for (double s : se)
    if (std::isfinite(s)) known.push_back(s);
  const double typical = known.empty() ? fallback : median(known);
  std::vector<double> out;
  for (double s : se) out.push_back(std::isfinite(s) ? std::max(s * s, typical * typical / 4) : typical * typical);
  return out;
}

double expected_improvement(const Posterior& p, double incumbent) {
  const double sd = std::sqrt(p.variance);
  if (sd <= 0) return std::max(p.mean - incumbent, 0.0);
  const double z = (p.mean - incumbent) / sd;
  const double cdf = 0.5 * std::erfc(-z / std::sqrt(2.0)), pdf = std::exp(-z * z / 2) / std::sqrt(2 * std::numbers::pi);
  return (p.mean - incumbent) * cdf + sd * pdf;
}

}  // namespace resos::optimise
