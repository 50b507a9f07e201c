#pragma once
// Setup of the fractions (docs/method.md §1) and of each fraction's boundary window
// (docs/method.md §2).
//
// The setup fixes, before anything is packed, how the diameter range is cut into fractions
// D_i = (t_{i−1}, t_i] and from which diameter range each fraction's sample is drawn:
// (t_{i−1}, ρ_i·t_i], the active spheres (≤ t_i) plus the boundary spheres of its window.
//
// Numerics: the coarse fractions of a wide PSD hold number shares far below double precision
// at 1 (1 − F(t) ~ 1e-14 for a four-decade mixture), so every share here is summed directly over
// the classes it covers, and F(t) = 1 − r is evaluated as S(t) = Σ_{s_ν > t} p_ν ≤ r (S summed
// from the largest class down). The cdf values reported (cdf_lower, cdf_upper) are for display.
#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include "resos/number_distribution.hpp"

namespace resos {

// β when fewer than two of m, K/N, β are given: the smallest mean count of the largest class in
// the last sample that systematic sampling turns into at least one sphere of it (docs/method.md §3:
// the count differs from its mean by less than 1).
inline constexpr double default_beta = 1.0;
// K/N when neither m nor K/N is given (docs/method.md §1: "e.g. 0.5").
inline constexpr double default_active_share = 0.5;
// Packing density assumed to estimate a sample's box edge before packing, L³ = V/φ_guess.
// High on purpose: the densest state reached gives the smallest L and the largest d_max/L, and
// random packings of the size ranges a window holds stay below ~0.74; overestimating φ only
// overestimates d_max/L (by (φ_guess/φ)^{1/3}: +5 % at φ = 0.64).
inline constexpr double default_density_guess = 0.74;
// Largest expected d_max/L of a sample (docs/method.md §2; the minimum image needs d_max < L/2).
// A wider window lowers the estimate towards the measured densities (bench/README.md, "RESOS").
inline constexpr double default_dmax_over_l_limit = 0.4;
// Default box target: a fraction's sample whose expected d_max/L exceeds it is given more
// spheres, N·(x/t)³, so that its box holds the largest spheres as a box of the target does
// (docs/method.md §2, "Spheres per sample"). Applied when `estimate` or `setup` runs without --n.
inline constexpr double default_box_target = 0.2;
// Default sphere budget: the most spheres one repetition's samples hold together under a box
// target (docs/method.md §2): 10·N at the default N. One packing of Fuller3 at d_max/L 0.2
// (4.4·10⁵ spheres) fits; a mixture of ten or more fractions keeps about N per sample.
inline constexpr std::size_t default_sphere_budget = 500'000;
// Most fractions a setup may have (--fractions, or m following from K/N and β).
inline constexpr int max_fractions = 10000;
// Most classes --fraction-per-class takes (one fraction, and one packing, each): each fraction
// sums its window class by class, so this keeps a setup's work below ~2·10⁸ additions.
inline constexpr std::size_t max_fractions_per_class = 20000;

struct SetupOptions {
  std::size_t n = 50000;                      // N, spheres per packing
  std::optional<int> fractions;               // m
  std::optional<double> active_share;         // K/N
  std::optional<double> beta;                 // β: mean count of the largest class in the last sample
  std::vector<double> boundaries;             // user boundaries t_1 < … < t_{m−1} (replace m, K/N, β)
  bool fraction_per_class = false;            // one fraction per class of the PSD
  bool equal_weight = false;                  // t_i = F⁻¹(i/m) (needs m)
  double dmax_over_l_limit = default_dmax_over_l_limit;
  std::optional<double> boundary_ratio;       // ρ for every window (≥ 1; inf: up to T, the original study)
  bool no_boundary = false;                   // pack the active spheres only (naive hierarchical estimate)
  double density_guess = default_density_guess;
  std::optional<double> box_target;           // t: samples with expected d_max/L > t get more spheres (none: N each)
  std::size_t sphere_budget = default_sphere_budget;  // B: the most spheres all samples of a repetition hold under t
};

struct FractionSetup {
  int index = 0;                  // i, 1-based, over all m fractions (empty ones included)
  double lower = 0, upper = 0;    // t_{i−1}, t_i
  double p = 0;                   // p_i = F(t_i) − F(t_{i−1})
  bool empty = false;             // p_i = 0 (coinciding boundaries) or merged into its neighbour
  bool merged = false;            // emptied because its expected active count N·R_i was below 1
  bool last = false;              // the last non-empty fraction: sample (t_{i−1}, T], no boundary spheres
  std::size_t n = 0;              // spheres in its sample: N, or more under a box target
  double boundary_ratio = 1;      // ρ_i: the sample's diameters lie in (t_{i−1}, ρ_i·t_i]
  double window_upper = 0;        // ρ_i·t_i, the largest class diameter the sample may hold
  double cdf_lower = 0;           // F(t_{i−1})
  double cdf_upper = 0;           // F(ρ_i·t_i) (1 for the last fraction)
  double range_share = 0;         // F(ρ_i·t_i) − F(t_{i−1}), summed over its classes
  double active_share = 0;        // R_i = p_i / range_share
  double expected_active = 0;     // N·R_i
  double expected_boundary = 0;   // N·(1 − R_i)
  double d_min = 0, d_max = 0;    // smallest and largest class diameter the sample can hold
  double d_min_active = 0;        // smallest class diameter of the fraction itself
  double d_max_active = 0;        // largest class diameter of the fraction itself (≤ t_i)
  double size_ratio = 0;          // d_max / d_min
  double expected_box_length = 0; // L from L³ = n·E[π/6 d³]/φ_guess
  double expected_dmax_over_l = 0;
  bool over_limit = false;        // d_max/L above the limit even without boundary spheres
};

// The work a setup did, to check that it grows as m·log K, not m·K (K classes, m fractions).
struct SetupCost {
  std::size_t fraction_evaluations = 0;  // fractions computed (once each, twice if merged)
  std::size_t window_steps = 0;          // steps of the boundary-window searches
  std::size_t exact_window_tests = 0;    // windows summed class by class (comparisons near the limit)
};

struct Setup {
  std::string mode;               // "active_share" | "boundaries" | "per_class" | "equal_weight" | "single"
  std::size_t n = 0;              // N: spheres per sample, or the least a sample holds under a box target
  int fractions = 0;              // m, empty fractions included
  int effective = 0;              // non-empty fractions
  double active_share = 0;        // K/N (0 where the mode does not use it)
  double beta = 0;                // β requested or derived (0 where the mode does not use it)
  double beta_effective = 0;      // mean count of the largest class in the last sample
  double largest = 0;             // T = τ
  double largest_probability = 0; // p(τ)
  double dmax_over_l_limit = 0;
  double density_guess = 0;
  double box_target = 0;          // t (0: none, every sample holds N spheres)
  std::size_t sphere_budget = 0;  // B under a box target (0: none)
  std::optional<double> boundary_ratio;  // the user's ρ, if given
  bool no_boundary = false;
  std::vector<FractionSetup> fraction;  // all m fractions in increasing size
  std::vector<std::string> notes;       // what the user should know (merges, limits, m = 1)
  SetupCost cost;                       // not part of the result: for tests and benchmarks

  // The non-empty fractions in increasing size.
  std::vector<const FractionSetup*> nonempty() const;
  // Σ n_i over the non-empty fractions: the spheres one repetition packs at most.
  std::size_t spheres() const;
};

// Throws std::invalid_argument with a message naming the option for inconsistent options:
// all of m, K/N, β given and inconsistent, K/N outside (0, 1), β ≤ 0, N < 2, m outside
// 1..max_fractions, boundaries not increasing, ρ < 1, limits ≤ 0, incompatible modes, and
// --fraction-per-class on more than max_fractions_per_class classes.
Setup make_setup(const NumberDistribution& psd, const SetupOptions& options);

// K/N = 1 − (N·p(τ)/β)^{1/(m−1)} (docs/method.md §1), for m ≥ 2 and N·p(τ) < β.
double active_share_for(double n_p_tau, double beta, int m);
// The smallest m with N·p(τ)/(1 − K/N)^{m−1} ≥ β; 1 when N·p(τ) ≥ β.
int fractions_for(double n_p_tau, double beta, double active_share);

// docs/method.md §2, "Spheres per sample": the spheres each sample holds, from what each needs
// (need_i ≥ n, the count that brings its expected d_max/L to the box target). All needs fit when
// Σ ⌈need_i⌉ ≤ budget; otherwise each is capped at the common level λ with
// Σ min(need_i, λ) = budget (rounded down), and when even n each exceeds the budget, n each.
std::vector<std::size_t> sphere_counts(const std::vector<double>& need, std::size_t n, std::size_t budget);

// The setup the defaults give, within the d_max/L limit: with none of m, K/N, β, boundaries,
// per-class or equal-weight given, the default (one packing when N·p(τ) ≥ β,
// docs/method.md §1) may hold a sample that cannot fit a valid periodic box (Fuller3 at
// N = 20 000: d_max/L = 0.56). Then the first m = 2 … 12 at the default K/N (β follows) whose
// samples all stay below the limit is taken, with a note; otherwise make_setup's result.
// Under a box target the limit is checked after the spheres per sample are set: a sample that
// more spheres bring within the limit keeps the setup's fractions (Fuller3: one packing).
Setup make_setup_within_limit(const NumberDistribution& psd, const SetupOptions& options);

}  // namespace resos
