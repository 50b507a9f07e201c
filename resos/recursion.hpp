#pragma once
// The RESOS recursion (docs/method.md §4–§5) on plain numbers: weights, weighted volumes and containers
// of each fraction, the recursion over the fractions, and the skip / abort rules.
#include <cstddef>
#include <span>

namespace resos {

// Which term of C_{1..i} = max(C_i⁺, C_{1..i−1} + V_i) won.
enum class Branch {
  controlling,  // C_i⁺: fraction i's voids hold all smaller fractions
  floating,     // C_{1..i−1} + V_i: its spheres float in the smaller ones
};
const char* to_string(Branch branch);

// One fraction's terms (docs/method.md §4), from its sample and its packing's container volume C(z).
struct FractionTerms {
  double weight = 0;         // w_i = p_i / L_i
  double volume = 0;         // V_i = w_i·V_act
  double container = 0;      // C_i⁺ = w_i·(C(z) − V_bnd)
  double local_density = 0;  // φ_i = V_act / (C(z) − V_bnd)
};

// w_i = p_i / L_i (the general form: L_i varies with empty or merged fractions).
double fraction_weight(double p, std::size_t active_count);
FractionTerms fraction_terms(double p, std::size_t active_count, double v_active, double v_boundary, double container_volume);

struct RecursionStep {
  double threshold = 0;  // A_i = C_{1..i−1} + V_i
  double container = 0;  // C_{1..i}
  Branch branch = Branch::controlling;
};

// C_{1..i} = max(C_i⁺, C_{1..i−1} + V_i); for the first fraction pass previous = 0
// (C_{1..1} = C_1⁺, since C_1⁺ ≥ V_1). Controlling iff C_i⁺ > A_i.
RecursionStep recursion_step(double previous, double volume, double container_plus);
// C_{1..i} = A_i without C_i⁺ (skipped fraction, or packing aborted at C_i⁺ ≤ A_i): floating.
RecursionStep floating_step(double previous, double volume);

// Φ̂ = (V_1 + … + V_m) / C_{1..m}
double packing_estimate(double total_volume, double container);
// Φ̂ of fully packed fractions, in increasing size: the recursion from scratch.
double packing_estimate(std::span<const FractionTerms> fractions);

// Skip (docs/method.md §5): with b a lower bound on local densities, C_i⁺ ≤ V_i/b ≤ A_i, so C_{1..i} = A_i.
bool should_skip(double threshold, double volume, double bound);
// Abort (docs/method.md §5): total density at which w_i·(C − V_bnd) ≤ A_i: (V_act + V_bnd)/(A_i/w_i + V_bnd).
double abort_density(double v_active, double v_boundary, double threshold, double weight);

}  // namespace resos
