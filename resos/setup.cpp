#include "resos/setup.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <sstream>
#include <stdexcept>
#include <string>

namespace resos {
namespace {

std::string fmt(double x) {
  std::ostringstream s;
  s.precision(6);
  s << x;
  return s.str();
}

[[noreturn]] void fail(const std::string& message) { throw std::invalid_argument("setup: " + message); }

// Sums of non-negative values over index ranges in O(log K), each within a relative
// 2·log2(K)·ε of the exact sum (a segment tree: no cancellation, unlike prefix differences).
class RangeSums {
 public:
  explicit RangeSums(const std::vector<double>& x) {
    while (leaves_ < x.size()) leaves_ *= 2;
    node_.assign(2 * leaves_, 0.0);
    std::copy(x.begin(), x.end(), node_.begin() + static_cast<std::ptrdiff_t>(leaves_));
    for (std::size_t i = leaves_; i-- > 1;) node_[i] = node_[2 * i] + node_[2 * i + 1];
  }
  // Σ x[k] for k in [a, e]
  double sum(std::size_t a, std::size_t e) const {
    double total = 0.0;
    for (std::size_t l = a + leaves_, r = e + leaves_ + 1; l < r; l /= 2, r /= 2) {
      if (l & 1) total += node_[l++];
      if (r & 1) total += node_[--r];
    }
    return total;
  }

 private:
  std::size_t leaves_ = 1;
  std::vector<double> node_;
};

// The classes with p > 0, with survival sums S_k = Σ_{j>k} p_j summed from the largest class
// down, so the shares of the rare coarse classes keep their relative precision.
struct Classes {
  std::vector<double> s, p, v;       // diameter, number share, p·π/6·s³
  std::vector<double> survival;      // S_k
  std::vector<double> cdf;           // F(s_k), for display only
  RangeSums p_sums{{}}, v_sums{{}};  // for the window search only (the reported sums are sequential)

  explicit Classes(const NumberDistribution& psd) {
    for (std::size_t k = 0; k < psd.size(); ++k) {
      if (!(psd.probability[k] > 0.0)) continue;
      s.push_back(psd.diameter[k]);
      p.push_back(psd.probability[k]);
      v.push_back(psd.probability[k] * std::numbers::pi / 6.0 * std::pow(psd.diameter[k], 3));
    }
    if (s.empty()) fail("the number distribution is empty");
    survival.assign(s.size(), 0.0);
    for (std::size_t k = s.size() - 1; k-- > 0;) survival[k] = survival[k + 1] + p[k + 1];
    cdf.assign(s.size(), 0.0);
    double f = 0.0;
    for (std::size_t k = 0; k < s.size(); ++k) cdf[k] = std::min(1.0, f += p[k]);
    p_sums = RangeSums(p);
    v_sums = RangeSums(v);
  }
  std::size_t size() const { return s.size(); }
  // t = F⁻¹(1 − q): the smallest class with S(s_k) ≤ q (relative slack for exact hand cases).
  // S never increases with k, so a bisection finds the class a scan from the smallest would.
  double quantile_of_survival(double q) const {
    const auto at = std::partition_point(survival.begin(), survival.end(), [&](double x) { return !(x <= q * (1.0 + 1e-12)); });
    return at == survival.end() ? s.back() : s[static_cast<std::size_t>(at - survival.begin())];
  }
  // Index of the first class with s > t (size() if none).
  std::size_t first_above(double t) const { return static_cast<std::size_t>(std::upper_bound(s.begin(), s.end(), t) - s.begin()); }
  // Number of classes with s ≤ t.
  std::size_t count_up_to(double t) const { return first_above(t); }
};

// Fills fraction `f` (lower, upper set) for window upper end class index `e` (inclusive).
void fill_range(FractionSetup& f, const Classes& c, std::size_t a, std::size_t b, std::size_t e, std::size_t n, double phi) {
  double p = 0.0, range = 0.0, vol = 0.0;
  for (std::size_t k = a; k <= e; ++k) {
    if (k <= b) p += c.p[k];
    range += c.p[k];
    vol += c.v[k];
  }
  const auto N = static_cast<double>(n);
  f.p = p;
  f.n = n;
  f.range_share = range;
  f.active_share = p / range;
  f.expected_active = N * f.active_share;
  f.expected_boundary = N - f.expected_active;
  f.d_min = c.s[a];
  f.d_min_active = c.s[a];
  f.d_max_active = c.s[b];
  f.d_max = c.s[e];
  f.window_upper = c.s[e];
  f.size_ratio = f.d_max / f.d_min;
  f.cdf_lower = a == 0 ? 0.0 : c.cdf[a - 1];
  f.cdf_upper = c.cdf[e];
  // L³ = N·E[π/6 d³]/φ_guess (docs/method.md §2: estimate of the box edge before packing)
  f.expected_box_length = std::cbrt(N * (vol / range) / phi);
  f.expected_dmax_over_l = f.d_max / f.expected_box_length;
}

// Does the window of classes [a, e] keep its expected d_max/L within the limit? Sums in class
// order from a, as fill_range reports them, so the choice never depends on the search.
bool window_fits(const Classes& c, std::size_t a, std::size_t e, const SetupOptions& o) {
  double range = 0.0, vol = 0.0;
  for (std::size_t k = a; k <= e; ++k) range += c.p[k], vol += c.v[k];
  const double box = std::cbrt(static_cast<double>(o.n) * (vol / range) / o.density_guess);
  return c.s[e] / box <= o.dmax_over_l_limit;
}

// docs/method.md §2: the largest window end e ≥ b (a class diameter) whose expected d_max/L
// stays within the limit; none if no window fits. The window [a, e] fits iff
// q(e) = s_e³·φ/(limit³·N) ≤ M(e) = Σv/Σp over [a, e]. q grows with e and M never falls, so no
// e with q(e) > M(hi) fits below hi either: each step cuts hi to the last e with q(e) ≤ M(hi),
// until q(hi) ≤ M(hi). Comparisons within `tol` of equality are left to window_fits.
std::optional<std::size_t> largest_window(const Classes& c, std::size_t a, std::size_t b, const SetupOptions& o, SetupCost& cost) {
  const double limit = o.dmax_over_l_limit;
  const double k = o.density_guess / (limit * limit * limit * static_cast<double>(o.n));
  const double tol = 8.0 * (static_cast<double>(c.size()) + 64.0) * std::numeric_limits<double>::epsilon();
  std::size_t hi = c.size() - 1;
  for (;;) {
    ++cost.window_steps;
    const double m = c.v_sums.sum(a, hi) / c.p_sums.sum(a, hi);
    const double s_cap = std::cbrt(m * (1.0 + tol) / k) * (1.0 + tol);
    const auto end = std::upper_bound(c.s.begin() + static_cast<std::ptrdiff_t>(b), c.s.begin() + static_cast<std::ptrdiff_t>(hi) + 1, s_cap);
    const auto e = static_cast<std::size_t>(end - c.s.begin());
    if (e == b) return std::nullopt;  // no end in [b, hi] can fit
    if (e - 1 < hi) {
      hi = e - 1;
      continue;
    }
    const double q = k * c.s[hi] * c.s[hi] * c.s[hi];
    bool fits = q <= m * (1.0 - tol);
    if (!fits) {
      ++cost.exact_window_tests;
      fits = window_fits(c, a, hi, o);
    }
    if (fits) return hi;
    if (hi == b) return std::nullopt;
    --hi;
  }
}

// Fraction i of boundaries t[0..m] (t[0] = 0, t[m] = T); `last` is the last non-empty one.
FractionSetup compute_fraction(const Classes& c, const std::vector<double>& t, int i, int last, const SetupOptions& o, SetupCost& cost) {
  ++cost.fraction_evaluations;
  FractionSetup f;
  f.index = i;
  f.lower = t[static_cast<std::size_t>(i - 1)];
  f.upper = t[static_cast<std::size_t>(i)];
  const std::size_t a = c.first_above(f.lower);
  const std::size_t end = c.count_up_to(f.upper);
  if (a >= end) {  // no class in (t_{i−1}, t_i]: p_i = 0
    f.empty = true;
    f.cdf_lower = f.cdf_upper = a == 0 ? 0.0 : c.cdf[a - 1];
    f.window_upper = f.upper;
    return f;
  }
  const std::size_t b = end - 1;
  f.last = i == last;
  std::size_t e = b;  // window end: no boundary spheres
  if (f.last) {       // (t_{i−1}, T]
    e = c.size() - 1;
  } else if (o.boundary_ratio && !o.no_boundary) {  // user's ρ: window (t_i, ρ·t_i]
    const double rho = *o.boundary_ratio;
    e = std::isinf(rho) ? c.size() - 1 : std::max(b, c.count_up_to(rho * f.upper * (1.0 + 1e-12)) - 1);
  } else if (!o.no_boundary) {
    const std::optional<std::size_t> best = largest_window(c, a, b, o, cost);
    fill_range(f, c, a, b, best.value_or(b), o.n, o.density_guess);
    f.boundary_ratio = std::max(1.0, c.s[best.value_or(b)] / f.upper);
    f.over_limit = !best;
    return f;
  }
  fill_range(f, c, a, b, e, o.n, o.density_guess);
  f.boundary_ratio = !f.last && !o.no_boundary && o.boundary_ratio ? *o.boundary_ratio : 1.0;
  f.over_limit = f.expected_dmax_over_l > o.dmax_over_l_limit;
  return f;
}

// Every fraction for boundaries t, in one pass: a fraction whose sample would hold less than one
// active sphere on average is merged into the next one (t_i ← t_{i−1}), since its weight p_i/L_i
// would divide by L_i = 0. A merge changes fraction i + 1 only, which is computed next.
std::vector<FractionSetup> compute_fractions(const Classes& c, std::vector<double>& t, const SetupOptions& o, std::vector<int>& merged,
                                             SetupCost& cost) {
  const int m = static_cast<int>(t.size()) - 1;
  int last = 0;
  for (int i = 1; i <= m; ++i)
    if (c.first_above(t[static_cast<std::size_t>(i - 1)]) < c.count_up_to(t[static_cast<std::size_t>(i)])) last = i;
  std::vector<FractionSetup> out;
  out.reserve(static_cast<std::size_t>(m));
  for (int i = 1; i <= m; ++i) {
    FractionSetup f = compute_fraction(c, t, i, last, o, cost);
    if (!f.empty && !f.last && f.expected_active < 1.0) {
      merged.push_back(i);
      t[static_cast<std::size_t>(i)] = t[static_cast<std::size_t>(i - 1)];
      f = compute_fraction(c, t, i, last, o, cost);
      f.merged = true;
    }
    out.push_back(f);
  }
  return out;
}

void check_options(const SetupOptions& o) {
  if (o.n < 2) fail("--n: N must be at least 2 (got " + std::to_string(o.n) + ")");
  if (!(o.dmax_over_l_limit > 0.0 && std::isfinite(o.dmax_over_l_limit))) fail("--dmax-over-l: the d_max/L limit must be positive");
  if (!(o.density_guess > 0.0 && o.density_guess <= 1.0)) fail("--density-guess: φ_guess must lie in (0, 1]");
  if (o.box_target && !(*o.box_target > 0.0 && *o.box_target <= 0.5)) fail("--box-target: the target d_max/L must lie in (0, 0.5] (got " + fmt(*o.box_target) + ")");
  if (o.box_target && o.sphere_budget < o.n) fail("--sphere-budget: the budget must hold at least N = " + std::to_string(o.n) + " spheres");
  if (o.boundary_ratio && !(*o.boundary_ratio >= 1.0)) fail("--boundary-ratio: ρ must be at least 1 (got " + fmt(*o.boundary_ratio) + ")");
  if (o.active_share && !(*o.active_share > 0.0 && *o.active_share < 1.0))
    fail("--active-share: K/N must lie strictly between 0 and 1 (got " + fmt(*o.active_share) + ")");
  if (o.beta && !(*o.beta > 0.0 && std::isfinite(*o.beta))) fail("--beta: β must be positive (got " + fmt(*o.beta) + ")");
  if (o.fractions && (*o.fractions < 1 || *o.fractions > max_fractions))
    fail("--fractions: m must lie in 1.." + std::to_string(max_fractions) + " (got " + std::to_string(*o.fractions) + ")");
  const bool user = !o.boundaries.empty();
  if (user && o.fraction_per_class) fail("--boundaries and --fraction-per-class exclude each other");
  if ((user || o.fraction_per_class) && (o.fractions || o.active_share || o.beta || o.equal_weight))
    fail(std::string(user ? "--boundaries" : "--fraction-per-class") + " fixes the fractions: drop --fractions, --active-share, --beta and --equal-weight");
  if (o.equal_weight && (o.active_share || o.beta)) fail("--equal-weight takes --fractions only (not --active-share or --beta)");
  if (o.equal_weight && !o.fractions) fail("--equal-weight needs --fractions M");
}

// The user's boundaries below T (one at T adds nothing).
void user_boundaries(const SetupOptions& o, double T, std::vector<double>& t) {
  if (o.boundaries.size() >= static_cast<std::size_t>(max_fractions))
    fail("--boundaries: " + std::to_string(o.boundaries.size()) + " boundaries give more than the " + std::to_string(max_fractions) +
         " fractions a setup may have");
  for (const double b : o.boundaries) {
    if (!(b > 0.0 && std::isfinite(b))) fail("--boundaries: boundary " + fmt(b) + " is not a positive diameter");
    if (b > T) fail("--boundaries: boundary " + fmt(b) + " lies above the largest diameter T = " + fmt(T));
    if (b <= t.back()) fail("--boundaries: boundaries must increase (" + fmt(b) + " after " + fmt(t.back()) + ")");
    if (b < T) t.push_back(b);
  }
}

// docs/method.md §1: any two of m, K/N, β fix the third. Sets s.mode, s.active_share, s.beta
// and the notes; returns m.
int resolve_active_share(const SetupOptions& o, double np, Setup& s) {
  s.mode = "active_share";
  std::optional<int> m = o.fractions;
  std::optional<double> a = o.active_share, beta = o.beta;
  if (m && a && beta) {
    if (*m == 1) fail("--fractions 1 uses no active share: drop --active-share or --beta");
    if (np >= *beta)
      fail("--fractions, --active-share and --beta are inconsistent: N·p(τ) = " + fmt(np) + " ≥ β = " + fmt(*beta) +
           ", so one packing is representative (m = 1); give two of them");
    const double expected = active_share_for(np, *beta, *m);
    if (!(std::abs(expected - *a) <= 1e-9 * std::max(1.0, *a)))
      fail("--fractions, --active-share and --beta are inconsistent (K/N = 1 − (N·p(τ)/β)^{1/(m−1)}): with m = " + std::to_string(*m) +
           " and β = " + fmt(*beta) + ", K/N would be " + fmt(expected) + ", not " + fmt(*a) + "; give two of them");
    beta.reset();
  }
  if (!m && !a) a = default_active_share;
  if (!(m && a) && !beta) beta = default_beta;
  auto representative = [&] { return "N·p(τ) = " + fmt(np) + " ≥ β = " + fmt(*beta) + ": one packing is representative, m = 1"; };
  if (m && a) {  // β follows: β = N·p(τ)/(1 − K/N)^{m−1}
    s.active_share = *m > 1 ? *a : 1.0;
    s.beta = np / std::pow(1.0 - *a, *m - 1);
  } else if (m) {  // K/N follows
    if (np >= *beta) {
      if (*m > 1) s.notes.push_back(representative());
      m = 1;
    } else if (*m == 1) {
      s.notes.push_back("m = 1: the last sample holds N·p(τ) = " + fmt(np) + " spheres of the largest class on average, below β = " + fmt(*beta));
    }
    s.beta = *beta;
    s.active_share = *m > 1 ? active_share_for(np, *beta, *m) : 1.0;
  } else {  // m follows from K/N and β
    m = fractions_for(np, *beta, *a);
    s.beta = *beta;
    s.active_share = *m > 1 ? *a : 1.0;
    if (*m == 1) s.notes.push_back(representative());
  }
  if (*m == 1) s.mode = "single";
  return *m;
}

// The boundaries t_0 = 0 < t_1 ≤ … ≤ t_m = T of the mode the options choose; sets s.mode.
std::vector<double> boundaries_for(const Classes& c, const SetupOptions& o, double np, Setup& s) {
  std::vector<double> t{0.0};
  if (!o.boundaries.empty()) {
    s.mode = "boundaries";
    user_boundaries(o, s.largest, t);
  } else if (o.fraction_per_class) {
    s.mode = "per_class";
    if (c.size() > max_fractions_per_class)
      fail("--fraction-per-class: the number distribution has " + std::to_string(c.size()) + " classes, more than the " +
           std::to_string(max_fractions_per_class) + " fractions it may give; lower classes_per_decade in the mixture file or give --fractions");
    for (std::size_t k = 0; k + 1 < c.size(); ++k) t.push_back(c.s[k]);
  } else if (o.equal_weight) {
    s.mode = "equal_weight";
    const int m = *o.fractions;
    for (int i = 1; i < m; ++i) t.push_back(c.quantile_of_survival(1.0 - static_cast<double>(i) / m));  // F⁻¹(i/m)
  } else {
    const int m = resolve_active_share(o, np, s);
    for (int i = 1; i < m; ++i) t.push_back(c.quantile_of_survival(std::pow(1.0 - s.active_share, i)));  // F⁻¹(1 − (1 − K/N)^i)
  }
  t.push_back(s.largest);
  return t;
}

// The counts and the notes on merged, over-limit and empty fractions.
void summarise(Setup& s, const std::vector<int>& merged) {
  for (int i : merged)
    s.notes.push_back("fraction " + std::to_string(i) + " merged into the next one: its sample would hold less than one active sphere");
  s.fractions = static_cast<int>(s.fraction.size());
  for (const auto& f : s.fraction) {
    if (f.empty) continue;
    ++s.effective;
    if (f.last) s.beta_effective = static_cast<double>(f.n) * s.largest_probability / f.range_share;  // n·p(τ): N·p(τ) when n = N
    if (f.over_limit)
      s.notes.push_back("fraction " + std::to_string(f.index) + ": expected d_max/L = " + fmt(f.expected_dmax_over_l) + " is above the limit " +
                        fmt(s.dmax_over_l_limit) + (f.expected_boundary > 0 ? "" : " even without boundary spheres") +
                        "; use more fractions or a larger N");
  }
  if (s.effective < s.fractions)
    s.notes.push_back(std::to_string(s.fractions - s.effective) + " of " + std::to_string(s.fractions) + " fractions are empty: effective m = " +
                      std::to_string(s.effective));
}

// docs/method.md §2, "Spheres per sample": a sample of n instead of N spheres has an edge
// (n/N)^{1/3} longer, so d_max/L = x reaches the target t at need = N·(x/t)³.
void assign_sphere_counts(Setup& s, const SetupOptions& o) {
  std::vector<FractionSetup*> samples;
  for (auto& f : s.fraction)
    if (!f.empty) samples.push_back(&f);
  std::vector<double> need;
  for (const FractionSetup* f : samples) {
    const double x = f->expected_dmax_over_l / *o.box_target;
    need.push_back(std::max(1.0, x * x * x) * static_cast<double>(o.n));
  }
  const std::vector<std::size_t> count = sphere_counts(need, o.n, o.sphere_budget);
  s.box_target = *o.box_target;
  s.sphere_budget = o.sphere_budget;
  bool capped = false;  // a sample held below its need by the budget
  for (std::size_t k = 0; k < samples.size(); ++k) {
    capped = capped || static_cast<double>(count[k]) < need[k];
    FractionSetup& f = *samples[k];
    const double scale = static_cast<double>(count[k]) / static_cast<double>(o.n);
    f.n = count[k];
    f.expected_active *= scale;
    f.expected_boundary *= scale;
    f.expected_box_length *= std::cbrt(scale);
    f.expected_dmax_over_l = f.d_max / f.expected_box_length;
    f.over_limit = f.over_limit && f.expected_dmax_over_l > o.dmax_over_l_limit;
  }
  if (o.n * samples.size() > o.sphere_budget)
    s.notes.push_back("the " + std::to_string(samples.size()) + " samples of N = " + std::to_string(o.n) + " spheres exceed the sphere budget " +
                      std::to_string(o.sphere_budget) + ": every sample holds N spheres");
  else if (capped)
    s.notes.push_back("the box target " + fmt(*o.box_target) + " needs more than the sphere budget " + std::to_string(o.sphere_budget) +
                      ": the largest samples are capped, and their d_max/L stays above the target");
}

}  // namespace

std::vector<std::size_t> sphere_counts(const std::vector<double>& need, std::size_t n, std::size_t budget) {
  const std::size_t k = need.size();
  std::vector<std::size_t> out(k, n);
  if (k == 0 || n * k > budget) return out;
  std::size_t total = 0;
  for (std::size_t i = 0; i < k; ++i) total += out[i] = std::max(n, static_cast<std::size_t>(std::ceil(need[i])));
  if (total <= budget) return out;
  // λ: with needs ascending a_1 ≤ … ≤ a_k, the first j with Σ_{i<j} a_i + (k − j + 1)·a_j ≥ B
  std::vector<double> a = need;
  std::sort(a.begin(), a.end());
  double below = 0.0, level = a.back();
  for (std::size_t j = 0; j < k; ++j) {
    const double rest = static_cast<double>(k - j);
    if (below + rest * a[j] >= static_cast<double>(budget)) {
      level = (static_cast<double>(budget) - below) / rest;
      break;
    }
    below += a[j];
  }
  for (std::size_t i = 0; i < k; ++i) out[i] = std::max(n, static_cast<std::size_t>(std::floor(std::min(need[i], level))));
  return out;
}

std::size_t Setup::spheres() const {
  std::size_t total = 0;
  for (const auto& f : fraction) total += f.empty ? 0 : f.n;
  return total;
}

std::vector<const FractionSetup*> Setup::nonempty() const {
  std::vector<const FractionSetup*> out;
  for (const auto& f : fraction)
    if (!f.empty) out.push_back(&f);
  return out;
}

double active_share_for(double n_p_tau, double beta, int m) {
  if (m < 2) throw std::invalid_argument("setup: K/N is defined for m ≥ 2 fractions");
  return 1.0 - std::pow(n_p_tau / beta, 1.0 / (m - 1));
}

int fractions_for(double n_p_tau, double beta, double active_share) {
  if (n_p_tau >= beta) return 1;
  // (m − 1)·ln(1 − K/N) ≤ ln(N·p(τ)/β), both sides negative
  const double steps = std::log(n_p_tau / beta) / std::log(1.0 - active_share);
  const double m = 1.0 + std::ceil(steps - 1e-9);
  if (!(m <= static_cast<double>(max_fractions)))
    fail("K/N = " + fmt(active_share) + " and β = " + fmt(beta) + " need " + fmt(m) + " fractions (more than " + std::to_string(max_fractions) +
         "); raise --active-share or --n");
  return static_cast<int>(m);
}

Setup make_setup(const NumberDistribution& psd, const SetupOptions& o) {
  check_options(o);
  const Classes c(psd);
  Setup s;
  s.n = o.n;
  s.largest = c.s.back();
  s.largest_probability = c.p.back();
  s.dmax_over_l_limit = o.dmax_over_l_limit;
  s.density_guess = o.density_guess;
  s.boundary_ratio = o.boundary_ratio;
  s.no_boundary = o.no_boundary;
  const double np = static_cast<double>(o.n) * s.largest_probability;  // N·p(τ)
  std::vector<double> t = boundaries_for(c, o, np, s);
  std::vector<int> merged;
  s.fraction = compute_fractions(c, t, o, merged, s.cost);
  if (o.box_target) assign_sphere_counts(s, o);
  summarise(s, merged);
  return s;
}

namespace {

bool any_over_limit(const Setup& s) {
  for (const FractionSetup* f : s.nonempty())
    if (f->over_limit) return true;
  return false;
}

}  // namespace

Setup make_setup_within_limit(const NumberDistribution& psd, const SetupOptions& o) {
  Setup s = make_setup(psd, o);
  const bool defaults = !o.fractions && !o.active_share && !o.beta && o.boundaries.empty() && !o.fraction_per_class && !o.equal_weight;
  if (!defaults || !any_over_limit(s)) return s;
  for (int m = 2; m <= 12; ++m) {
    SetupOptions t = o;
    t.fractions = m;
    t.active_share = default_active_share;
    Setup c = make_setup(psd, t);
    if (any_over_limit(c)) continue;
    std::ostringstream note;
    note.precision(4);  // as %.4g
    note << "the default setup (m = " << s.fractions << ") has a sample over the d_max/L limit; took m = " << m << " at K/N = "
         << default_active_share << " instead (give --fractions, --active-share or --beta to choose)";
    c.notes.push_back(note.str());
    return c;
  }
  return s;
}

}  // namespace resos
