#include "resos/setup.hpp"

#include <algorithm>
#include <cmath>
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

// The classes with p > 0, with survival sums S_k = Σ_{j>k} p_j summed from the largest class
// down, so the shares of the rare coarse classes keep their relative precision.
struct Classes {
  std::vector<double> s, p, v;       // diameter, number share, p·π/6·s³
  std::vector<double> survival;      // S_k
  std::vector<double> cdf;           // F(s_k), for display only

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
  }
  std::size_t size() const { return s.size(); }
  // t = F⁻¹(1 − q): the smallest class with S(s_k) ≤ q (relative slack for exact hand cases).
  double quantile_of_survival(double q) const {
    for (std::size_t k = 0; k < size(); ++k)
      if (survival[k] <= q * (1.0 + 1e-12)) return s[k];
    return s.back();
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
  // L³ = N·E[π/6 d³]/φ_guess (§5: estimate of the box edge before packing)
  f.expected_box_length = std::cbrt(N * (vol / range) / phi);
  f.expected_dmax_over_l = f.d_max / f.expected_box_length;
}

// Computes every fraction for boundaries t[0..m] (t[0] = 0, t[m] = T), choosing windows.
std::vector<FractionSetup> compute_fractions(const Classes& c, const std::vector<double>& t, const SetupOptions& o) {
  const int m = static_cast<int>(t.size()) - 1;
  std::vector<FractionSetup> out(static_cast<std::size_t>(m));
  int last = 0;
  for (int i = 1; i <= m; ++i) {
    const std::size_t a = c.first_above(t[i - 1]);
    const std::size_t end = c.count_up_to(t[i]);
    if (a < end) last = i;
  }
  for (int i = 1; i <= m; ++i) {
    FractionSetup& f = out[static_cast<std::size_t>(i - 1)];
    f.index = i;
    f.lower = t[static_cast<std::size_t>(i - 1)];
    f.upper = t[static_cast<std::size_t>(i)];
    const std::size_t a = c.first_above(f.lower);
    const std::size_t end = c.count_up_to(f.upper);
    if (a >= end) {  // no class in (t_{i−1}, t_i]: p_i = 0
      f.empty = true;
      f.cdf_lower = f.cdf_upper = a == 0 ? 0.0 : c.cdf[a - 1];
      f.window_upper = f.upper;
      continue;
    }
    const std::size_t b = end - 1;
    f.last = i == last;
    if (f.last) {  // (t_{i−1}, T]: no boundary spheres
      fill_range(f, c, a, b, c.size() - 1, o.n, o.density_guess);
      f.boundary_ratio = 1.0;
      f.over_limit = f.expected_dmax_over_l > o.dmax_over_l_limit;
      continue;
    }
    if (o.no_boundary) {
      fill_range(f, c, a, b, b, o.n, o.density_guess);
      f.boundary_ratio = 1.0;
      f.over_limit = f.expected_dmax_over_l > o.dmax_over_l_limit;
      continue;
    }
    if (o.boundary_ratio) {  // user's ρ: window (t_i, ρ·t_i]
      const double rho = *o.boundary_ratio;
      const std::size_t e = std::isinf(rho) ? c.size() - 1 : std::max(b, c.count_up_to(rho * f.upper * (1.0 + 1e-12)) - 1);
      fill_range(f, c, a, b, e, o.n, o.density_guess);
      f.boundary_ratio = rho;
      f.over_limit = f.expected_dmax_over_l > o.dmax_over_l_limit;
      continue;
    }
    // §5: the largest window whose expected d_max/L stays below the limit. Running sums over
    // candidate upper ends e = b, b+1, … (each a class diameter).
    double p = 0.0, range = 0.0, vol = 0.0;
    for (std::size_t k = a; k <= b; ++k) p += c.p[k], range += c.p[k], vol += c.v[k];
    std::size_t best = b;
    bool found = false;
    const auto N = static_cast<double>(o.n);
    for (std::size_t e = b;; ++e) {
      if (e > b) range += c.p[e], vol += c.v[e];
      const double box = std::cbrt(N * (vol / range) / o.density_guess);
      if (c.s[e] / box <= o.dmax_over_l_limit) best = e, found = true;
      if (e + 1 >= c.size()) break;
    }
    fill_range(f, c, a, b, best, o.n, o.density_guess);
    f.boundary_ratio = std::max(1.0, c.s[best] / f.upper);
    f.over_limit = !found;
  }
  return out;
}

}  // namespace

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
  if (!(m <= 10000.0))
    fail("K/N = " + fmt(active_share) + " and β = " + fmt(beta) + " need " + fmt(m) + " fractions (more than 10000); raise --active-share or --n");
  return static_cast<int>(m);
}

Setup make_setup(const NumberDistribution& psd, const SetupOptions& o) {
  if (o.n < 2) fail("--n: N must be at least 2 (got " + std::to_string(o.n) + ")");
  if (!(o.dmax_over_l_limit > 0.0)) fail("--dmax-over-l: the d_max/L limit must be positive");
  if (!(o.density_guess > 0.0 && o.density_guess <= 1.0)) fail("--density-guess: φ_guess must lie in (0, 1]");
  if (o.boundary_ratio && !(*o.boundary_ratio >= 1.0)) fail("--boundary-ratio: ρ must be at least 1 (got " + fmt(*o.boundary_ratio) + ")");
  if (o.active_share && !(*o.active_share > 0.0 && *o.active_share < 1.0))
    fail("--active-share: K/N must lie strictly between 0 and 1 (got " + fmt(*o.active_share) + ")");
  if (o.beta && !(*o.beta > 0.0 && std::isfinite(*o.beta))) fail("--beta: β must be positive (got " + fmt(*o.beta) + ")");
  if (o.fractions && (*o.fractions < 1 || *o.fractions > 10000)) fail("--fractions: m must lie in 1..10000 (got " + std::to_string(*o.fractions) + ")");
  const bool user = !o.boundaries.empty();
  if (user && o.fraction_per_class) fail("--boundaries and --fraction-per-class exclude each other");
  if ((user || o.fraction_per_class) && (o.fractions || o.active_share || o.beta || o.equal_weight))
    fail(std::string(user ? "--boundaries" : "--fraction-per-class") + " fixes the fractions: drop --fractions, --active-share, --beta and --equal-weight");
  if (o.equal_weight && (o.active_share || o.beta)) fail("--equal-weight takes --fractions only (not --active-share or --beta)");
  if (o.equal_weight && !o.fractions) fail("--equal-weight needs --fractions M");

  const Classes c(psd);
  Setup s;
  s.n = o.n;
  s.largest = c.s.back();
  s.largest_probability = c.p.back();
  s.dmax_over_l_limit = o.dmax_over_l_limit;
  s.density_guess = o.density_guess;
  s.boundary_ratio = o.boundary_ratio;
  s.no_boundary = o.no_boundary;
  const double T = s.largest;
  const double np = static_cast<double>(o.n) * s.largest_probability;  // N·p(τ)

  std::vector<double> t{0.0};
  if (user) {
    s.mode = "boundaries";
    for (std::size_t k = 0; k < o.boundaries.size(); ++k) {
      const double b = o.boundaries[k];
      if (!(b > 0.0 && std::isfinite(b))) fail("--boundaries: boundary " + fmt(b) + " is not a positive diameter");
      if (b > T) fail("--boundaries: boundary " + fmt(b) + " lies above the largest diameter T = " + fmt(T));
      if (b <= t.back()) fail("--boundaries: boundaries must increase (" + fmt(b) + " after " + fmt(t.back()) + ")");
      if (b < T) t.push_back(b);
    }
  } else if (o.fraction_per_class) {
    s.mode = "per_class";
    for (std::size_t k = 0; k + 1 < c.size(); ++k) t.push_back(c.s[k]);
  } else if (o.equal_weight) {
    s.mode = "equal_weight";
    const int m = *o.fractions;
    for (int i = 1; i < m; ++i) t.push_back(c.quantile_of_survival(1.0 - static_cast<double>(i) / m));  // F⁻¹(i/m)
  } else {
    // Any two of m, K/N, β fix the third (§3).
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
        fail("--fractions, --active-share and --beta are inconsistent (K/N = 1 − (N·p(τ)/β)^{1/(m−1)}): with m = " +
             std::to_string(*m) + " and β = " + fmt(*beta) + ", K/N would be " + fmt(expected) + ", not " + fmt(*a) + "; give two of them");
      beta.reset();
    }
    if (!m && !a) a = default_active_share;
    if (!(m && a) && !beta) beta = default_beta;
    if (m && a) {  // β follows: β = N·p(τ)/(1 − K/N)^{m−1}
      s.active_share = *m > 1 ? *a : 1.0;
      s.beta = np / std::pow(1.0 - *a, *m - 1);
    } else if (m) {  // K/N follows
      if (np >= *beta) {
        if (*m > 1) s.notes.push_back("N·p(τ) = " + fmt(np) + " ≥ β = " + fmt(*beta) + ": one packing is representative, m = 1");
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
      if (*m == 1) s.notes.push_back("N·p(τ) = " + fmt(np) + " ≥ β = " + fmt(*beta) + ": one packing is representative, m = 1");
    }
    if (*m == 1) s.mode = "single";
    for (int i = 1; i < *m; ++i) t.push_back(c.quantile_of_survival(std::pow(1.0 - s.active_share, i)));  // F⁻¹(1 − (1 − K/N)^i)
  }
  t.push_back(T);

  // Fractions whose sample would hold less than one active sphere on average are merged into
  // the next one (t_i ← t_{i−1}): their weight p_i/L_i would otherwise divide by L_i = 0.
  std::vector<FractionSetup> fractions;
  std::vector<int> merged;
  for (;;) {
    fractions = compute_fractions(c, t, o);
    int merge = 0;
    for (const auto& f : fractions)
      if (!f.empty && !f.last && f.expected_active < 1.0) {
        merge = f.index;
        break;
      }
    if (merge == 0) break;
    merged.push_back(merge);
    t[static_cast<std::size_t>(merge)] = t[static_cast<std::size_t>(merge - 1)];
  }
  for (int i : merged) {
    auto& f = fractions[static_cast<std::size_t>(i - 1)];
    f.merged = true;
    s.notes.push_back("fraction " + std::to_string(i) + " merged into the next one: its sample would hold less than one active sphere");
  }
  s.fraction = std::move(fractions);
  s.fractions = static_cast<int>(s.fraction.size());
  for (const auto& f : s.fraction) {
    if (f.empty) continue;
    ++s.effective;
    if (f.last) s.beta_effective = np / f.range_share;
    if (f.over_limit)
      s.notes.push_back("fraction " + std::to_string(f.index) + ": expected d_max/L = " + fmt(f.expected_dmax_over_l) + " is above the limit " +
                        fmt(o.dmax_over_l_limit) + (f.expected_boundary > 0 ? "" : " even without boundary spheres") +
                        "; use more fractions or a larger N");
  }
  if (s.effective < s.fractions)
    s.notes.push_back(std::to_string(s.fractions - s.effective) + " of " + std::to_string(s.fractions) + " fractions are empty: effective m = " +
                      std::to_string(s.effective));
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
