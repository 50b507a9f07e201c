#pragma once
// A particle mixture as the user describes it (docs/mixture-format.md): components, each with a density,
// a share of the mixture and its own PSD. Plain values; parsing lives in io/mixture_file.hpp.
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "resos/number_distribution.hpp"

namespace resos {

// What a list of shares or a cumulative curve counts.
enum class ShareBasis { mass, volume, number };

enum class PsdLaw { discrete, sieve, rrsb, lognormal, andreasen, funk_dinger };

// One component's PSD exactly as given in the file (diameters in the mixture's unit).
struct PsdSpec {
  PsdLaw law = PsdLaw::discrete;
  ShareBasis basis = ShareBasis::mass;       // what `shares` / `passing` count
  std::vector<double> diameters;             // discrete: class diameters
  std::vector<double> shares;                // discrete: share of each diameter (%)
  std::vector<double> eigen_densities;       // discrete, optional: packing density of each diameter alone
  std::vector<double> sizes;                 // sieve: sieve sizes, increasing
  std::vector<double> passing;               // sieve: cumulative % passing at each size
  double d_prime = 0, n = 0;                 // rrsb: F(d) = 1 − exp(−(d/d′)^n)
  double median = 0, sigma = 0;              // lognormal: median diameter, sigma of ln d
  double q = 0;                              // andreasen / funk_dinger exponent
  double d_min = 0, d_max = 0;               // truncation of analytic laws (andreasen: d_min optional)
  int classes_per_decade = 0;                // 0: the mixture's value
  std::string csv_file;                      // sieve imported from a CSV table: its path ("" otherwise)
};

struct Component {
  std::string name;
  std::optional<double> density;             // particle density, g/cm³ (required for mass shares)
  double share = 0;                          // percent of the mixture, on the mixture's share_basis
  PsdSpec psd;
  std::optional<double> eigen_density;       // measured packing density of the component alone
  int line = 0;                              // line of the [[component]] header in the file
};

struct Mixture {
  std::string name;
  std::string source;                        // file the mixture came from ("" if built in code)
  std::string unit = "mm";                   // nm | um | mm: unit of every diameter
  ShareBasis share_basis = ShareBasis::mass; // how Component::share is given
  int classes_per_decade = 20;               // discretisation of analytic laws
  std::vector<Component> components;
};

// One class of the discretised mixture: the unit the analytical models and the number
// distribution are built from. Classes (lower, diameter], represented by `diameter`.
struct SizeClass {
  double diameter = 0;                       // representative diameter s_ν (right endpoint; for a
                                             // sieve class the models use sqrt(lower·diameter))
  double lower = 0;                          // left endpoint (0 for a discrete size)
  double volume_fraction = 0;                // share of the mixture's solid volume, Σ = 1
  int component = 0;                         // index into Mixture::components
  std::optional<double> eigen_density;       // from the file, per diameter or per component
  bool from_law = false;                     // a class of an analytic law's grid (not a listed size)
};

// The diameters whose number weight v/d³ a double holds, with room for N·d³ (mixture's unit).
inline constexpr double min_class_diameter = 1e-100;
inline constexpr double max_class_diameter = 1e100;
// The smallest number share a component, or a diameter or sieve size the file lists, may hold:
// below it the share loses its precision or vanishes (doubles end near 2.2e-308), i.e. the
// size ratio to the finest classes is beyond what one number distribution can hold.
inline constexpr double min_number_share = 1e-300;

// A class that the number distribution cannot represent: its component (index into
// Mixture::components) and diameter, for the reader to name the key.
class ClassRangeError : public std::invalid_argument {
 public:
  ClassRangeError(const std::string& what, int component, double diameter)
      : std::invalid_argument(what), component(component), diameter(diameter) {}
  int component;
  double diameter;
};

// Size classes of every component, with volume fractions of the whole mixture
// (docs/mixture-format.md conversions: v_c = (w_c/ρ_c)/Σ(w/ρ), class volume share inside its
// component).
std::vector<SizeClass> size_classes(const Mixture& mixture);

// The mixture's number distribution: class weight ∝ volume_fraction / s_ν³, equal diameters
// merged, normalised. Throws ClassRangeError for a diameter outside
// [min_class_diameter, max_class_diameter] and for a component, or a listed (not from_law)
// class, whose number share would fall below min_number_share: nothing is dropped silently.
NumberDistribution number_distribution(const std::vector<SizeClass>& classes);
inline NumberDistribution number_distribution(const Mixture& mixture) { return number_distribution(size_classes(mixture)); }

// Volume share v_c of each component in the mixture's solid volume, Σ = 1:
// v_c = (w_c/ρ_c)/Σ(w/ρ) for mass shares, the share itself for volume shares.
// Throws std::invalid_argument (no components, missing density, zero volume).
std::vector<double> component_volume_shares(const Mixture& mixture);

// The classes of one component's PSD with volume_fraction = volume share inside the component
// (Σ = 1) and component = 0. `mixture_classes_per_decade` applies where the PSD sets none.
// Throws std::invalid_argument on a PSD that cannot be discretised.
std::vector<SizeClass> component_size_classes(const Component& component, int mixture_classes_per_decade);

const char* to_string(ShareBasis basis);
const char* to_string(PsdLaw law);

}  // namespace resos
