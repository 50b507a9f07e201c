// Analytical packing models: CPM, LPDM, LMPM, Toufar (formulas and sources: models.hpp,
// docs/models.md). CPM, LPDM and LMPM share one algebraic form: with y normalised and classes
// sorted coarse to fine, the inverse packing density when class i dominates is linear in y,
//   1/γ_i = Σ_j M_ij y_j,
//   M_ii = 1/β_i,  M_ij = 1 − b_ij (1 − 1/β_j) for coarser j < i,  M_ij = a_ij/β_j for finer j > i,
// which is de Larrard's γ_i = β_i / (1 − Σ_{j<i}[1 − β_i + b_ij β_i (1 − 1/β_j)] y_j
//                                      − Σ_{j>i}[1 − a_ij β_i/β_j] y_j) after using Σ y = 1,
// and Yu & Standish's V_T^i with a = 1 − f(r), b = 1 − g(r). So one matrix builder serves all three.
#include "models/models.hpp"

// GCC 12 reports a false -Wmaybe-uninitialized inside Eigen's AVX-512 reductions (-march=native).
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <numeric>
#include <sstream>
#include <stdexcept>

namespace resos::models {

namespace {

std::string str(double x) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.6g", x);
  return buf;
}

[[noreturn]] void bad(const std::string& what) { throw std::invalid_argument(what); }

bool same_size(double a, double b) { return std::abs(a - b) <= 1e-9 * std::max(std::abs(a), std::abs(b)); }

std::string class_name(const ModelClass& c) {
  if (c.lower > 0) return "class (" + str(c.lower) + ", " + str(c.upper) + "]";
  return "class d = " + str(c.diameter);
}

// Coarse to fine; ties broken by every field so the order (and so every result) does not
// depend on the input order.
bool coarser(const ModelClass& a, const ModelClass& b) {
  if (a.diameter != b.diameter) return a.diameter > b.diameter;
  if (a.upper != b.upper) return a.upper > b.upper;
  if (a.lower != b.lower) return a.lower > b.lower;
  const double ea = a.eigen_density.value_or(-1), eb = b.eigen_density.value_or(-1);
  if (ea != eb) return ea > eb;
  return a.volume_fraction > b.volume_fraction;
}

using Interaction = std::function<double(double)>;  // of d_fine/d_coarse in (0, 1]

// M of the header comment, for classes sorted coarse to fine.
Eigen::MatrixXd linear_model_matrix(const Eigen::VectorXd& d, const Eigen::VectorXd& beta, const Interaction& loosening,
                                    const Interaction& wall) {
  const Eigen::Index n = d.size();
  Eigen::MatrixXd m(n, n);
  for (Eigen::Index i = 0; i < n; ++i) {
    for (Eigen::Index j = 0; j < n; ++j) {
      if (j == i) {
        m(i, j) = 1.0 / beta(i);
      } else if (j < i) {  // j coarser: wall effect of j on the dominant class i
        const double b = wall(d(i) / d(j));
        m(i, j) = 1.0 - b * (1.0 - 1.0 / beta(j));
      } else {  // j finer: loosening effect of j on the dominant class i
        m(i, j) = loosening(d(j) / d(i)) / beta(j);
      }
    }
  }
  return m;
}

double clamp_ratio(double r) { return std::clamp(r, 0.0, 1.0); }

}  // namespace

const char* to_string(EigenSource source) {
  switch (source) {
    case EigenSource::file: return "file";
    case EigenSource::simulated: return "simulated";
    case EigenSource::given: return "given";
  }
  return "?";
}

double loosening_effect(double fine_over_coarse) {
  const double r = clamp_ratio(fine_over_coarse);
  return std::sqrt(1.0 - std::pow(1.0 - r, 1.02));
}

double wall_effect(double fine_over_coarse) {
  const double r = clamp_ratio(fine_over_coarse);
  return 1.0 - std::pow(1.0 - r, 1.50);
}

double yu_standish_f(double r) {
  r = clamp_ratio(r);
  return std::pow(1.0 - r, 3.3) + 2.8 * r * std::pow(1.0 - r, 2.7);
}

double yu_standish_g(double r) {
  r = clamp_ratio(r);
  return (1.0 - r) * (1.0 - r) + 0.4 * r * std::pow(1.0 - r, 3.7);
}

double toufar_ks(double x) {
  if (!(x > 0.0)) return 0.0;
  if (std::isinf(x)) return 1.0;
  return 1.0 - (1.0 + 4.0 * x) / std::pow(1.0 + x, 4);
}

double toufar_ks_modified(double x) {
  // Goltermann et al. (1997): below x = 0.4753 the original k_s (≈ 6x² near 0: fines hardly
  // counted as filling voids) is replaced by its chord to the origin, k_s = 0.3881·x/0.4753.
  constexpr double x0 = 0.4753, ks0 = 0.3881;
  if (x < x0) return x > 0.0 ? ks0 * x / x0 : 0.0;
  return toufar_ks(x);
}

double toufar_binary(double phi_fine, double phi_coarse, double y_fine, double d_fine, double d_coarse, bool modified) {
  const double y_coarse = 1.0 - y_fine;
  if (y_coarse <= 0.0) return phi_fine;
  if (y_fine <= 0.0) return phi_coarse;
  const double kd = (d_coarse - d_fine) / (d_coarse + d_fine);
  // x: bulk volume of the fines over the voids of the coarse skeleton
  const double x = (y_fine / phi_fine) / (y_coarse * (1.0 - phi_coarse) / phi_coarse);
  const double ks = modified ? toufar_ks_modified(x) : toufar_ks(x);
  return 1.0 / (y_fine / phi_fine + y_coarse / phi_coarse - y_coarse * (1.0 / phi_coarse - 1.0) * kd * ks);
}

double cpm_packing_density(const std::vector<double>& y, const std::vector<double>& beta, const std::vector<double>& gamma,
                           double compaction_index) {
  const std::size_t n = y.size();
  if (n == 0 || beta.size() != n || gamma.size() != n) bad("cpm_packing_density: inputs of different lengths");
  const std::size_t m = static_cast<std::size_t>(std::min_element(gamma.begin(), gamma.end()) - gamma.begin());
  const double gamma_min = gamma[m];
  if (std::isinf(compaction_index)) return gamma_min;
  if (!(compaction_index > 0.0)) bad("compaction index K = " + str(compaction_index) + " must be positive");
  // K(t) = Σ (y_i/β_i)/(t + 1/γ_min − 1/γ_i), t = 1/φ − 1/γ_min > 0, falls monotonically with t.
  // Bracket: the dominant term alone reaches K at t_lo = (y_m/β_m)/K, so K(t_lo) ≥ K; every term
  // is ≤ (y_i/β_i)/t, so K(t_hi) ≤ K at t_hi = Σ(y_i/β_i)/K.
  auto k_of = [&](double t) {
    double k = 0.0;
    for (std::size_t i = 0; i < n; ++i) k += (y[i] / beta[i]) / (t + (1.0 / gamma_min - 1.0 / gamma[i]));
    return k;
  };
  double sum = 0.0;
  for (std::size_t i = 0; i < n; ++i) sum += y[i] / beta[i];
  double lo = (y[m] / beta[m]) / compaction_index, hi = sum / compaction_index;
  if (!(lo > 0.0)) bad("cpm_packing_density: the dominant class has no volume");
  if (k_of(hi) > compaction_index) hi *= 2.0;  // rounding only
  // Bisection in log t: halves the bracket's ratio each step; 200 steps reach double precision.
  for (int it = 0; it < 200 && hi > lo * (1.0 + 1e-15); ++it) {
    const double mid = std::sqrt(lo * hi);
    if (k_of(mid) > compaction_index) lo = mid;
    else hi = mid;
  }
  const double t = std::sqrt(lo * hi);
  return 1.0 / (t + 1.0 / gamma_min);
}

std::vector<ModelClass> model_classes(const std::vector<SizeClass>& classes) {
  std::vector<ModelClass> out;
  // Accumulated Σ y/φ per merged class, to form the harmonic mean; NaN once a part lacks φ.
  std::vector<double> specific_volume;
  for (const SizeClass& s : classes) {
    if (!(std::isfinite(s.diameter) && s.diameter > 0.0)) bad("size class with diameter " + str(s.diameter));
    if (!(std::isfinite(s.lower) && s.lower >= 0.0 && s.lower < s.diameter))
      bad("size class (" + str(s.lower) + ", " + str(s.diameter) + "] has a bad lower bound");
    if (!(std::isfinite(s.volume_fraction) && s.volume_fraction >= 0.0))
      bad("size class d = " + str(s.diameter) + " has volume fraction " + str(s.volume_fraction));
    if (s.volume_fraction == 0.0) continue;
    ModelClass c;
    c.lower = s.lower;
    c.upper = s.diameter;
    c.diameter = s.lower > 0.0 ? std::sqrt(s.lower * s.diameter) : s.diameter;
    c.volume_fraction = s.volume_fraction;
    c.eigen_density = s.eigen_density;
    c.eigen_source = EigenSource::file;
    c.components = {s.component};
    auto same = std::find_if(out.begin(), out.end(),
                             [&](const ModelClass& o) { return same_size(o.upper, c.upper) && same_size(o.lower, c.lower); });
    const double v = c.eigen_density ? c.volume_fraction / *c.eigen_density : std::nan("");
    if (same == out.end()) {
      out.push_back(c);
      specific_volume.push_back(v);
      continue;
    }
    const std::size_t k = static_cast<std::size_t>(same - out.begin());
    same->volume_fraction += c.volume_fraction;
    specific_volume[k] += v;  // NaN propagates: any part without φ leaves the merge without one
    if (std::find(same->components.begin(), same->components.end(), s.component) == same->components.end())
      same->components.push_back(s.component);
  }
  for (std::size_t k = 0; k < out.size(); ++k) {
    if (out[k].components.size() < 2) continue;
    if (std::isnan(specific_volume[k])) out[k].eigen_density.reset();
    else out[k].eigen_density = out[k].volume_fraction / specific_volume[k];  // Σy / Σ(y/φ)
  }
  std::sort(out.begin(), out.end(), coarser);
  return out;
}

namespace {

// The classes the models use: checked (diameter, volume fraction, eigen-density), those with a
// positive volume fraction, coarsest first.
std::vector<ModelClass> checked_classes(const std::vector<ModelClass>& input) {
  std::vector<ModelClass> cls;
  for (const ModelClass& c : input) {
    if (!(std::isfinite(c.diameter) && c.diameter > 0.0)) bad(class_name(c) + ": diameter must be positive and finite");
    if (!(std::isfinite(c.volume_fraction) && c.volume_fraction >= 0.0))
      bad(class_name(c) + ": volume fraction " + str(c.volume_fraction) + " must be non-negative and finite");
    if (!c.eigen_density)
      bad(class_name(c) + ": no eigen-density (give eigen_density in the mixture file, or use --eigen simulate)");
    const double e = *c.eigen_density;
    if (!(e > 0.0 && e < 1.0)) bad(class_name(c) + ": eigen-density " + str(e) + " is outside (0, 1)");
    if (c.volume_fraction > 0.0) cls.push_back(c);
  }
  if (cls.empty()) bad("the models need at least one class with a positive volume fraction");
  std::sort(cls.begin(), cls.end(), coarser);
  return cls;
}

// Toufar for many classes: successive binary combination. The composite so far is one material:
// its Toufar density φ_C, volume y_C and characteristic diameter exp(Σ y ln d / Σ y).
double toufar_successive(const Eigen::VectorXd& d, const Eigen::VectorXd& y, const Eigen::VectorXd& phi, bool fine_first,
                         bool modified) {
  const Eigen::Index n = d.size();
  const Eigen::Index first = fine_first ? n - 1 : 0, step = fine_first ? -1 : 1;
  double phi_c = phi(first), y_c = y(first), log_d = y(first) * std::log(d(first));
  for (Eigen::Index k = first + step; k >= 0 && k < n; k += step) {
    const double d_c = std::exp(log_d / y_c), y_total = y_c + y(k);
    if (fine_first)  // composite = fine material, class k = coarse
      phi_c = toufar_binary(phi_c, phi(k), y_c / y_total, std::min(d_c, d(k)), d(k), modified);
    else  // composite = coarse skeleton, class k = fine
      phi_c = toufar_binary(phi(k), phi_c, y(k) / y_total, d(k), std::max(d_c, d(k)), modified);
    y_c = y_total;
    log_d += y(k) * std::log(d(k));
  }
  return phi_c;
}

// The linear-model quantities per class (docs/models.md): CPM's virtual densities β_i and
// partial densities γ_i, the LPDM's γ_i on the actual eigen-densities, the LMPM's V_T^i.
struct LinearModels {
  Eigen::VectorXd beta, cpm_gamma, lpdm_gamma, lmpm_v;
};

LinearModels linear_models(const Eigen::VectorXd& d, const Eigen::VectorXd& y, const Eigen::VectorXd& phi, double K) {
  LinearModels m;
  // CPM: β_i = φ_i (1 + 1/K), the virtual density of a class whose actual density at K is φ_i.
  m.beta = std::isinf(K) ? phi : Eigen::VectorXd(phi * (1.0 + 1.0 / K));
  m.cpm_gamma = (linear_model_matrix(d, m.beta, loosening_effect, wall_effect) * y).cwiseInverse();
  // LPDM: the linear model on the actual eigen-densities.
  m.lpdm_gamma = (linear_model_matrix(d, phi, loosening_effect, wall_effect) * y).cwiseInverse();
  // LMPM: V_T^i with a = 1 − f(r), b = 1 − g(r), on specific volumes V_i = 1/φ_i.
  m.lmpm_v = linear_model_matrix(d, phi, [](double x) { return 1.0 - yu_standish_f(x); }, [](double x) { return 1.0 - yu_standish_g(x); }) * y;
  return m;
}

// The per-class table of the results, and the class whose CPM compaction term is largest.
void add_class_details(const std::vector<ModelClass>& cls, const Eigen::VectorXd& y, const LinearModels& m, ModelResults& r) {
  const double K = r.compaction_index;
  r.classes.resize(cls.size());
  for (std::size_t i = 0; i < cls.size(); ++i) {
    const auto e = static_cast<Eigen::Index>(i);
    ClassDetail& c = r.classes[i];
    c.model_class = cls[i];
    c.model_class.volume_fraction = y(e);  // normalised
    c.beta = m.beta(e);
    c.cpm_gamma = m.cpm_gamma(e);
    c.lpdm_gamma = m.lpdm_gamma(e);
    c.lmpm_specific_volume = m.lmpm_v(e);
    c.cpm_compaction_term = std::isinf(K) ? 0.0 : (y(e) / m.beta(e)) / (1.0 / r.cpm - 1.0 / m.cpm_gamma(e));
  }
  r.cpm_largest_term = r.cpm_dominant;
  if (!std::isinf(K))
    for (std::size_t i = 0; i < r.classes.size(); ++i)
      if (r.classes[i].cpm_compaction_term > r.classes[r.cpm_largest_term].cpm_compaction_term) r.cpm_largest_term = i;
}

}  // namespace

ModelResults evaluate_models(const std::vector<ModelClass>& input, const ModelOptions& options) {
  const double K = options.compaction_index;
  if (std::isnan(K) || !(K > 0.0)) bad("compaction index K = " + str(K) + " must be positive (or inf)");
  const std::vector<ModelClass> cls = checked_classes(input);

  const Eigen::Index n = static_cast<Eigen::Index>(cls.size());
  Eigen::VectorXd d(n), y(n), phi(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const ModelClass& c = cls[static_cast<std::size_t>(i)];
    d(i) = c.diameter;
    y(i) = c.volume_fraction;
    phi(i) = *c.eigen_density;
  }
  y /= y.sum();

  ModelResults r;
  r.compaction_index = K;
  const LinearModels m = linear_models(d, y, phi, K);
  for (Eigen::Index i = 0; i < n; ++i)
    if (m.beta(i) >= 1.0)
      r.warnings.push_back(class_name(cls[static_cast<std::size_t>(i)]) + ": virtual eigen-density β = " + str(m.beta(i)) +
                           " ≥ 1 (eigen-density " + str(phi(i)) + " too high for K = " + str(K) + ")");
  Eigen::Index arg = 0;
  r.cpm_virtual = m.cpm_gamma.minCoeff(&arg);
  r.cpm_dominant = static_cast<std::size_t>(arg);
  r.lpdm = m.lpdm_gamma.minCoeff(&arg);
  r.lpdm_dominant = static_cast<std::size_t>(arg);
  r.lmpm = 1.0 / m.lmpm_v.maxCoeff(&arg);
  r.lmpm_dominant = static_cast<std::size_t>(arg);

  const std::vector<double> yv(y.data(), y.data() + n), bv(m.beta.data(), m.beta.data() + n),
      gv(m.cpm_gamma.data(), m.cpm_gamma.data() + n);
  r.cpm = cpm_packing_density(yv, bv, gv, K);

  // Toufar in the order of ModelOptions::toufar_order.
  const bool fine_first = options.toufar_order == ModelOptions::ToufarOrder::fine_to_coarse;
  r.toufar = toufar_successive(d, y, phi, fine_first, false);
  r.toufar_modified = toufar_successive(d, y, phi, fine_first, true);
  r.toufar_order = fine_first ? "fine_to_coarse" : "coarse_to_fine";
  add_class_details(cls, y, m, r);
  return r;
}

namespace {

// Characters shown, not bytes: the table holds UTF-8 (φ, β, γ, →, ∞).
std::size_t display_width(std::string_view s) {
  std::size_t w = 0;
  for (unsigned char c : s) w += (c & 0xC0) != 0x80 ? 1 : 0;
  return w;
}

std::string pad(const std::string& s, std::size_t width, bool right = false) {
  const std::size_t w = display_width(s);
  if (w >= width) return s;
  return right ? std::string(width - w, ' ') + s : s + std::string(width - w, ' ');
}

std::string fixed(double v, int digits) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

std::string short_number(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.4g", v);
  return buf;
}

}  // namespace

std::string format_models_table(const ModelResults& r, std::string_view unit, const std::vector<ReferenceRow>& beside) {
  if (r.classes.empty()) return "Analytical packing models: no classes\n";
  std::ostringstream os;
  const bool finite_k = std::isfinite(r.compaction_index);
  const std::string k_text = finite_k ? str(r.compaction_index) : "inf";
  const std::string u = unit.empty() ? "" : " " + std::string(unit);
  os << "Analytical packing models: " << r.classes.size() << " class" << (r.classes.size() == 1 ? "" : "es")
     << ", CPM compaction index K = " << k_text << "\n";
  std::vector<std::string> sizes;
  std::size_t size_width = display_width("diameter" + (unit.empty() ? std::string() : " [" + std::string(unit) + "]"));
  for (const ClassDetail& c : r.classes) {
    const ModelClass& m = c.model_class;
    sizes.push_back(m.lower > 0 ? short_number(m.diameter) + " (" + short_number(m.lower) + "–" + short_number(m.upper) + ")"
                                : short_number(m.diameter));
    size_width = std::max(size_width, display_width(sizes.back()));
  }
  const std::vector<std::string> head = {"volume %", "eigen φ", "β_i", "γ_i", "K_i", "LPDM γ_i"};
  os << "  " << pad("class", 5, true) << "  "
     << pad("diameter" + (unit.empty() ? std::string() : " [" + std::string(unit) + "]"), size_width);
  for (const std::string& h : head) os << "  " << pad(h, 9, true);
  os << "  source\n";
  for (std::size_t i = 0; i < r.classes.size(); ++i) {
    const ClassDetail& c = r.classes[i];
    const ModelClass& m = c.model_class;
    os << "  " << pad(std::to_string(i + 1), 5, true) << "  " << pad(sizes[i], size_width);
    const std::vector<std::string> cells = {fixed(100.0 * m.volume_fraction, 3), fixed(*m.eigen_density, 5), fixed(c.beta, 5),
                                            fixed(c.cpm_gamma, 5),
                                            finite_k ? short_number(c.cpm_compaction_term) : std::string("–"),
                                            fixed(c.lpdm_gamma, 5)};
    for (const std::string& cell : cells) os << "  " << pad(cell, 9, true);
    os << "  " << to_string(m.eigen_source) << (i == r.cpm_dominant ? "   ← CPM dominant class (min γ_i)" : "") << "\n";
  }
  os << "\n  " << pad("model", 46) << "packing density\n";
  auto row = [&](const std::string& name, double v, std::optional<double> se = {}) {
    os << "  " << pad(name, 46) << fixed(v, 4);
    if (se) os << " ± " << fixed(*se, 4);
    os << "\n";
  };
  row("CPM, K = " + k_text + " (de Larrard 1999)", r.cpm);
  row("CPM virtual packing density γ = min γ_i", r.cpm_virtual);
  row("LPDM (Stovall, de Larrard & Buil 1986)", r.lpdm);
  row("LMPM (Yu & Standish 1991)", r.lmpm);
  row("Toufar (Toufar, Born & Klose 1976)", r.toufar);
  row("modified Toufar (Goltermann et al. 1997)", r.toufar_modified);
  for (const ReferenceRow& b : beside) row(b.name, b.value, b.standard_error);
  const ClassDetail& dom = r.classes[r.cpm_dominant];
  os << "\n  CPM dominant class: " << r.cpm_dominant + 1 << " (d = " << short_number(dom.model_class.diameter) << u
     << ", γ_i = " << fixed(dom.cpm_gamma, 5) << ")";
  if (finite_k && r.cpm_largest_term != r.cpm_dominant)
    os << "; largest compaction term K_i: class " << r.cpm_largest_term + 1;
  os << "\n";
  for (const std::string& w : r.warnings) os << "  warning: " << w << "\n";
  return os.str();
}

}  // namespace resos::models
