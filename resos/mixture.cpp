// Discretisation of a mixture's PSDs into size classes and the conversions of
// docs/mixture-format.md: mass share → volume share → number weight.
#include "resos/mixture.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <numeric>
#include <sstream>
#include <stdexcept>
#include <string>

namespace resos {

namespace {

constexpr std::size_t max_classes = 1'000'000;  // guards against an absurd classes_per_decade

std::string str(double x) {
  std::ostringstream os;
  os.precision(10);
  os << x;
  return os.str();
}

[[noreturn]] void bad(const std::string& what) { throw std::invalid_argument(what); }

bool positive_finite(double x) { return std::isfinite(x) && x > 0.0; }

// Geometric grid s_0 = d_min < s_1 < … < s_K = d_max with equal ratios and
// K = ⌈c·log10(d_max/d_min)⌉ classes, so at least c classes per decade; the last class ends
// exactly at d_max.
std::vector<double> geometric_grid(double d_min, double d_max, int per_decade) {
  const double decades = std::log10(d_max / d_min);
  const double k_real = std::ceil(per_decade * decades - 1e-9);
  if (!(k_real < static_cast<double>(max_classes)))
    bad("the grid from " + str(d_min) + " to " + str(d_max) + " with " + std::to_string(per_decade) +
        " classes per decade has more than " + std::to_string(max_classes) + " classes");
  const int k = std::max(1, static_cast<int>(k_real));
  std::vector<double> s(static_cast<std::size_t>(k) + 1);
  for (int i = 0; i <= k; ++i) s[static_cast<std::size_t>(i)] = d_min * std::pow(d_max / d_min, static_cast<double>(i) / k);
  s.front() = d_min;
  s.back() = d_max;
  return s;
}

// F(b) − F(a) of the untruncated law, written to keep precision in both tails.
double law_mass(const PsdSpec& psd, double a, double b) {
  switch (psd.law) {
    case PsdLaw::rrsb: {
      // F(d) = 1 − exp(−(d/d′)^n): F(b) − F(a) = exp(−x_a)·(1 − exp(−(x_b − x_a)))
      const double xa = std::pow(a / psd.d_prime, psd.n), xb = std::pow(b / psd.d_prime, psd.n);
      return std::exp(-xa) * -std::expm1(-(xb - xa));
    }
    case PsdLaw::lognormal: {
      // F(d) = Φ((ln d − ln median)/σ); use the tail on the side of the class (erfc form)
      const double za = std::log(a / psd.median) / psd.sigma, zb = std::log(b / psd.median) / psd.sigma;
      if (za >= 0.0) return 0.5 * (std::erfc(za / std::sqrt(2.0)) - std::erfc(zb / std::sqrt(2.0)));
      return 0.5 * (std::erfc(-zb / std::sqrt(2.0)) - std::erfc(-za / std::sqrt(2.0)));
    }
    case PsdLaw::andreasen:
    case PsdLaw::funk_dinger:
      // F(d) ∝ d^q; the truncation to [d_min, d_max] is the renormalisation done by the caller
      // (which makes a truncated Andreasen curve the Funk–Dinger curve)
      return std::pow(b / psd.d_max, psd.q) - std::pow(a / psd.d_max, psd.q);
    case PsdLaw::discrete:
    case PsdLaw::sieve:
      break;
  }
  bad("law_mass: not an analytic law");
}

void check_analytic(const PsdSpec& psd) {
  const std::string law = to_string(psd.law);
  switch (psd.law) {
    case PsdLaw::rrsb:
      if (!positive_finite(psd.d_prime)) bad(law + ": d_prime must be positive");
      if (!positive_finite(psd.n)) bad(law + ": n must be positive");
      break;
    case PsdLaw::lognormal:
      if (!positive_finite(psd.median)) bad(law + ": median must be positive");
      if (!positive_finite(psd.sigma)) bad(law + ": sigma must be positive");
      break;
    case PsdLaw::andreasen:
    case PsdLaw::funk_dinger:
      if (!positive_finite(psd.q)) bad(law + ": q must be positive");
      break;
    default:
      break;
  }
  if (!positive_finite(psd.d_max)) bad(law + ": d_max must be positive");
  const bool d_min_optional = psd.law == PsdLaw::andreasen;
  if (d_min_optional ? !(std::isfinite(psd.d_min) && psd.d_min >= 0.0) : !positive_finite(psd.d_min))
    bad(law + ": d_min must be positive");
  if (!(psd.d_min < psd.d_max)) bad(law + ": d_min (" + str(psd.d_min) + ") must be below d_max (" + str(psd.d_max) + ")");
}

struct RawClass {
  double diameter, lower, share;  // share on the PSD's basis, any scale
  std::optional<double> eigen_density;
};

std::vector<RawClass> analytic_classes(const PsdSpec& psd, int per_decade) {
  check_analytic(psd);
  std::vector<RawClass> out;
  double d_lo = psd.d_min;
  if (psd.law == PsdLaw::andreasen && psd.d_min == 0.0) {
    // Untruncated Andreasen curve: the grid starts where F = 1 % (at most four decades below
    // d_max); the mass finer than that, F(d_lo) = (d_lo/d_max)^q, becomes one class at d_lo.
    d_lo = psd.d_max * std::max(std::pow(0.01, 1.0 / psd.q), 1e-4);
    const std::vector<double> s = geometric_grid(d_lo, psd.d_max, per_decade);
    out.push_back({d_lo, d_lo * d_lo / s[1], std::pow(d_lo / psd.d_max, psd.q), std::nullopt});
  }
  const std::vector<double> s = geometric_grid(d_lo, psd.d_max, per_decade);
  for (std::size_t k = 1; k < s.size(); ++k) out.push_back({s[k], s[k - 1], law_mass(psd, s[k - 1], s[k]), std::nullopt});
  double total = 0.0;
  for (const RawClass& c : out) total += c.share;
  if (!(total > 0.0) || !std::isfinite(total))
    bad(std::string(to_string(psd.law)) + ": the law has no mass between d_min = " + str(d_lo) + " and d_max = " + str(psd.d_max));
  return out;
}

std::vector<RawClass> sieve_classes(const PsdSpec& psd, int per_decade) {
  const auto& s = psd.sizes;
  const auto& p = psd.passing;
  if (s.empty()) bad("sieve: no sizes");
  if (s.size() != p.size()) bad("sieve: " + std::to_string(s.size()) + " sizes but " + std::to_string(p.size()) + " passing values");
  for (std::size_t k = 0; k < s.size(); ++k) {
    if (!positive_finite(s[k])) bad("sieve: size " + str(s[k]) + " is not positive");
    if (k > 0 && !(s[k] > s[k - 1])) bad("sieve: sizes must increase (" + str(s[k]) + " after " + str(s[k - 1]) + ")");
    if (!(std::isfinite(p[k]) && p[k] >= 0.0 && p[k] <= 100.0 * (1.0 + 1e-12))) bad("sieve: passing " + str(p[k]) + " is outside [0, 100]");
    if (k > 0 && p[k] < p[k - 1]) bad("sieve: cumulative passing decreases (" + str(p[k]) + " after " + str(p[k - 1]) + ")");
  }
  if (!(p.back() > 0.0)) bad("sieve: nothing passes the largest sieve");
  // The share passing the first sieve is one class (lower, s_0]: lower = d_min if given, else
  // one grid step below s_0 (the ratio of the first two sieves, or 10^(1/c) for a single sieve).
  double lower = psd.d_min;
  if (!(lower > 0.0)) lower = s.size() > 1 ? s[0] * s[0] / s[1] : s[0] / std::pow(10.0, 1.0 / per_decade);
  if (!(lower < s[0])) bad("sieve: d_min (" + str(lower) + ") must be below the first size (" + str(s[0]) + ")");
  std::vector<RawClass> out;
  out.push_back({s[0], lower, p[0], std::nullopt});
  for (std::size_t k = 1; k < s.size(); ++k) out.push_back({s[k], s[k - 1], p[k] - p[k - 1], std::nullopt});
  return out;
}

std::vector<RawClass> discrete_classes(const PsdSpec& psd) {
  const auto& d = psd.diameters;
  if (d.empty()) bad("discrete: no diameters");
  if (d.size() != psd.shares.size())
    bad("discrete: " + std::to_string(d.size()) + " diameters but " + std::to_string(psd.shares.size()) + " shares");
  if (!psd.eigen_densities.empty() && psd.eigen_densities.size() != d.size())
    bad("discrete: " + std::to_string(d.size()) + " diameters but " + std::to_string(psd.eigen_densities.size()) + " eigen_densities");
  std::vector<RawClass> out;
  for (std::size_t k = 0; k < d.size(); ++k) {
    if (!positive_finite(d[k])) bad("discrete: diameter " + str(d[k]) + " is not positive");
    if (!(std::isfinite(psd.shares[k]) && psd.shares[k] >= 0.0)) bad("discrete: share " + str(psd.shares[k]) + " is negative or not finite");
    std::optional<double> eigen;
    if (!psd.eigen_densities.empty()) {
      const double e = psd.eigen_densities[k];
      if (!(e > 0.0 && e < 1.0)) bad("discrete: eigen density " + str(e) + " is outside (0, 1)");
      eigen = e;
    }
    out.push_back({d[k], 0.0, psd.shares[k], eigen});
  }
  std::stable_sort(out.begin(), out.end(), [](const RawClass& a, const RawClass& b) { return a.diameter < b.diameter; });
  return out;
}

}  // namespace

const char* to_string(ShareBasis basis) {
  switch (basis) {
    case ShareBasis::mass: return "mass";
    case ShareBasis::volume: return "volume";
    case ShareBasis::number: return "number";
  }
  return "?";
}

const char* to_string(PsdLaw law) {
  switch (law) {
    case PsdLaw::discrete: return "discrete";
    case PsdLaw::sieve: return "sieve";
    case PsdLaw::rrsb: return "rrsb";
    case PsdLaw::lognormal: return "lognormal";
    case PsdLaw::andreasen: return "andreasen";
    case PsdLaw::funk_dinger: return "funk_dinger";
  }
  return "?";
}

std::vector<SizeClass> component_size_classes(const Component& component, int mixture_classes_per_decade) {
  const PsdSpec& psd = component.psd;
  const int per_decade = psd.classes_per_decade > 0 ? psd.classes_per_decade : mixture_classes_per_decade;
  if (per_decade <= 0) bad("classes_per_decade must be positive");
  std::vector<RawClass> raw;
  switch (psd.law) {
    case PsdLaw::discrete: raw = discrete_classes(psd); break;
    case PsdLaw::sieve: raw = sieve_classes(psd, per_decade); break;
    default: raw = analytic_classes(psd, per_decade); break;
  }
  // Volume share of each class inside its component: one material, so a mass share is a volume
  // share; a number share n_ν becomes n_ν·s_ν³ (the class is represented by s_ν).
  double total = 0.0;
  for (RawClass& c : raw) {
    if (psd.basis == ShareBasis::number) c.share *= c.diameter * c.diameter * c.diameter;
    total += c.share;
  }
  if (!(total > 0.0) || !std::isfinite(total)) bad(std::string(to_string(psd.law)) + ": the PSD has no volume");
  std::vector<SizeClass> out;
  out.reserve(raw.size());
  for (const RawClass& c : raw) {
    if (c.share == 0.0) continue;  // empty sieve interval: no class
    SizeClass k;
    k.diameter = c.diameter;
    k.lower = c.lower;
    k.volume_fraction = c.share / total;
    k.component = 0;
    k.eigen_density = c.eigen_density ? c.eigen_density : component.eigen_density;
    k.from_law = psd.law != PsdLaw::discrete && psd.law != PsdLaw::sieve;
    out.push_back(k);
  }
  return out;
}

std::vector<double> component_volume_shares(const Mixture& mixture) {
  const auto& cs = mixture.components;
  if (cs.empty()) bad("the mixture has no components");
  if (mixture.share_basis == ShareBasis::number) bad("component shares by number are not supported (use mass or volume)");
  std::vector<double> v(cs.size());
  for (std::size_t c = 0; c < cs.size(); ++c) {
    const double w = cs[c].share;
    if (!(std::isfinite(w) && w >= 0.0)) bad("component " + cs[c].name + ": share " + str(w) + " is negative or not finite");
    v[c] = w;
    if (mixture.share_basis == ShareBasis::mass && cs.size() > 1) {
      // v_c ∝ w_c/ρ_c (with one component the density cancels)
      if (!cs[c].density) bad("component " + cs[c].name + ": density is needed to convert mass shares to volume");
      const double rho = *cs[c].density;
      if (!positive_finite(rho)) bad("component " + cs[c].name + ": density " + str(rho) + " is not positive");
      v[c] = w / rho;
    }
  }
  const double total = std::accumulate(v.begin(), v.end(), 0.0);
  if (!(total > 0.0) || !std::isfinite(total)) bad("the mixture has zero solid volume");
  for (double& x : v) x /= total;
  return v;
}

std::vector<SizeClass> size_classes(const Mixture& mixture) {
  const std::vector<double> v = component_volume_shares(mixture);
  std::vector<SizeClass> out;
  for (std::size_t c = 0; c < mixture.components.size(); ++c) {
    if (v[c] == 0.0) continue;
    std::vector<SizeClass> classes;
    try {
      classes = component_size_classes(mixture.components[c], mixture.classes_per_decade);
    } catch (const std::invalid_argument& e) {
      bad("component " + mixture.components[c].name + ": " + e.what());
    }
    for (SizeClass& k : classes) {
      k.volume_fraction *= v[c];  // share of the mixture's solid volume: v_c·q_ν
      k.component = static_cast<int>(c);
      out.push_back(k);
    }
  }
  return out;
}

namespace {

// Every component, and every listed class, keeps a number share ≥ min_number_share.
void check_number_shares(const std::vector<SizeClass>& classes, const std::vector<double>& w) {
  double total = 0.0;
  int components = 0;
  for (std::size_t k = 0; k < classes.size(); ++k) total += w[k], components = std::max(components, classes[k].component + 1);
  std::vector<double> share(static_cast<std::size_t>(components), 0.0), largest(share.size(), 0.0);
  for (std::size_t k = 0; k < classes.size(); ++k) {
    const auto c = static_cast<std::size_t>(classes[k].component);
    share[c] += w[k] / total;
    largest[c] = std::max(largest[c], classes[k].diameter);
    const double p = w[k] / total;
    if (!classes[k].from_law && classes[k].volume_fraction > 0.0 && !(p >= min_number_share))
      throw ClassRangeError("the diameter " + str(classes[k].diameter) + " would hold a number share of " + str(p) +
                                " of the spheres, below the " + str(min_number_share) +
                                " a number distribution keeps: its size ratio to the finest classes (or its share) is too extreme",
                            classes[k].component, classes[k].diameter);
  }
  for (std::size_t c = 0; c < share.size(); ++c)
    if (largest[c] > 0.0 && !(share[c] >= min_number_share))
      throw ClassRangeError("the component would hold a number share of " + str(share[c]) + " of the spheres, below the " +
                                str(min_number_share) + " a number distribution keeps: its size ratio to the finest classes (or its share or density) is too extreme",
                            static_cast<int>(c), largest[c]);
}

}  // namespace

NumberDistribution number_distribution(const std::vector<SizeClass>& classes) {
  // number weight ∝ v_c·q_ν / s_ν³ (docs/mixture-format.md); make_number_distribution merges
  // equal diameters
  std::vector<double> d, w;
  d.reserve(classes.size());
  w.reserve(classes.size());
  for (const SizeClass& k : classes) {
    if (!(k.diameter >= min_class_diameter && k.diameter <= max_class_diameter))
      throw ClassRangeError("the diameter " + str(k.diameter) + " lies outside " + str(min_class_diameter) + " to " + str(max_class_diameter) +
                                " (in the mixture's unit), where its number weight (share/d³) would overflow or vanish",
                            k.component, k.diameter);
    d.push_back(k.diameter);
    w.push_back(k.volume_fraction / (k.diameter * k.diameter * k.diameter));
  }
  check_number_shares(classes, w);
  return make_number_distribution(std::move(d), std::move(w));
}

}  // namespace resos
