#pragma once
// Analytical packing models (docs/models.md), computed beside the RESOS simulation from the
// mixture's size classes and each class's eigen-density (its packing density alone):
//
//   CPM   de Larrard's compressible packing model (de Larrard 1999, "Concrete Mixture
//         Proportioning", ch. 1): virtual packing density γ = min_i γ_i and the actual packing
//         density φ from the compaction index K = Σ_i (y_i/β_i)/(1/φ − 1/γ_i).
//   LPDM  the linear packing density model (Stovall, de Larrard & Buil 1986, Powder Technol.
//         48:1–12): the same linear dominant-class formula applied to the actual eigen-densities.
//   LMPM  Yu & Standish's linear-mixture packing model (Yu & Standish 1991, Ind. Eng. Chem.
//         Res. 30:1372–1385) on specific volumes V = 1/φ.
//   Toufar (Toufar, Born & Klose 1976/77) and its modified form (Goltermann, Johansen & Palbøl
//         1997, ACI Mater. J. 94:435–443), binary, extended to many classes by successive
//         combination from fine to coarse.
//
// Index convention: classes are sorted coarse to fine, i = 0 the coarsest (d_0 ≥ d_1 ≥ …).
// In a_ij (loosening) j > i is the finer class, in b_ij (wall effect) j < i the coarser one;
// i is always the dominant class. Every formula, its source and the choices made where the
// sources differ are in docs/models.md.
#include <cstddef>
#include <limits>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "resos/mixture.hpp"

namespace resos::models {

enum class EigenSource { file, simulated, given };
const char* to_string(EigenSource source);

// One class of the models: a discrete size, or a size range (lower, upper] represented by its
// geometric mean (de Larrard 1999: the equivalent diameter of a sieve class is sqrt(d_{i−1}·d_i)).
struct ModelClass {
  double diameter = 0;                    // characteristic diameter d_i
  double lower = 0;                       // 0: a discrete size
  double upper = 0;                       // = diameter for a discrete size
  double volume_fraction = 0;             // y_i, share of the solid volume
  std::optional<double> eigen_density;    // φ_i, packing density of the class alone, in (0, 1)
  EigenSource eigen_source = EigenSource::given;
  std::vector<int> components;            // Mixture::components indices merged into this class
};

// Model classes of a discretised mixture. Each discrete size or sieve/law class of each
// component is one class (sieve classes at sqrt(lower·diameter)); classes of different
// components with the same size range (relative difference < 1e-9) are merged: volume fractions
// add, and the eigen-density is the volume-weighted harmonic mean 1/Σ(y_k/φ_k)·Σy_k (the mean of
// specific volumes), which is what the linear models give for equal sizes, so merging does not
// change CPM, LPDM or LMPM. A merged class whose parts do not all have an eigen-density has none.
// Sorted coarse to fine. Throws std::invalid_argument on non-positive diameters or fractions.
std::vector<ModelClass> model_classes(const std::vector<SizeClass>& classes);

struct ModelOptions {
  // Compaction index of the CPM (de Larrard 1999, ch. 1: 4.1 simple pouring, 4.5 rodding,
  // 4.75 vibration, 9 vibration + compression 10 kPa); +∞ gives the virtual packing density.
  // The eigen-densities are taken as actual packing densities at this same K, so the virtual
  // eigen-density is β_i = φ_i·(1 + 1/K) (β_i = φ_i for K = ∞).
  double compaction_index = 9.0;
  // Toufar is binary. Many classes are combined two at a time, the composite of the classes
  // combined so far acting as one material (its Toufar density, its volume, and the volume-
  // weighted geometric mean of its diameters as characteristic diameter):
  //   fine_to_coarse: start from the finest class, add each next coarser class as the coarse
  //                   partner (default);
  //   coarse_to_fine: start from the coarsest, add each next finer class into the voids.
  enum class ToufarOrder { fine_to_coarse, coarse_to_fine };
  ToufarOrder toufar_order = ToufarOrder::fine_to_coarse;
};

// Per class, coarse to fine.
struct ClassDetail {
  ModelClass model_class;
  double beta = 0;               // β_i, virtual eigen-density used by the CPM
  double cpm_gamma = 0;          // γ_i, CPM virtual packing density when class i dominates
  double cpm_compaction_term = 0;// K_i = (y_i/β_i)/(1/φ − 1/γ_i) at the CPM solution (0 for K = ∞)
  double lpdm_gamma = 0;         // LPDM packing density when class i dominates
  double lmpm_specific_volume = 0;// LMPM V_T^i when class i dominates
};

struct ModelResults {
  double compaction_index = 9.0;
  std::vector<ClassDetail> classes;   // coarse to fine
  double cpm = 0;                      // CPM actual packing density at K
  double cpm_virtual = 0;              // CPM virtual packing density γ = min γ_i (same β_i)
  double lpdm = 0;
  double lmpm = 0;
  double toufar = 0;
  double toufar_modified = 0;
  std::string toufar_order;            // "fine_to_coarse" | "coarse_to_fine"
  // Dominant class of the CPM: the one whose γ_i is the minimum (it sets the virtual packing
  // density; de Larrard's "dominant class"). For finite K the class with the largest
  // compaction term K_i is reported too: the class closest to its own saturation.
  std::size_t cpm_dominant = 0;
  std::size_t cpm_largest_term = 0;
  std::size_t lpdm_dominant = 0;
  std::size_t lmpm_dominant = 0;       // argmax of V_T^i
  std::vector<std::string> warnings;
};

// Evaluates every model. Classes may come in any order and are sorted coarse to fine; classes
// with zero volume fraction are dropped; volume fractions are normalised to sum 1. Throws
// std::invalid_argument naming the class for: no classes, a non-finite or non-positive
// diameter, a negative or non-finite fraction, a missing eigen-density or one outside (0, 1),
// or K ≤ 0 / NaN.
ModelResults evaluate_models(const std::vector<ModelClass>& classes, const ModelOptions& options = {});

// A row shown beside the models (e.g. the RESOS estimate ± standard error, or a measurement).
struct ReferenceRow {
  std::string name;
  double value = 0;
  std::optional<double> standard_error;
};

// The side-by-side report: one line per class (diameter, volume %, eigen-density, β_i, γ_i,
// K_i), then one line per model, then the reference rows. `unit` labels the diameters.
std::string format_models_table(const ModelResults& results, std::string_view unit = "",
                                const std::vector<ReferenceRow>& beside = {});

// ---- The model formulas, exposed for tests and for callers that want one model ----------

// a_ij = sqrt(1 − (1 − d_j/d_i)^1.02): loosening effect of the finer class j on the dominant
// coarser class i (de Larrard 1999, ch. 1, CPM calibration). Argument: d_fine/d_coarse in (0, 1].
double loosening_effect(double fine_over_coarse);
// b_ij = 1 − (1 − d_i/d_j)^1.50: wall effect of the coarser class j on the dominant finer class i
// (de Larrard 1999, ch. 1, CPM calibration). Argument: d_fine/d_coarse in (0, 1].
double wall_effect(double fine_over_coarse);

// Yu & Standish (1991) interaction functions of the size ratio r = d_small/d_large in (0, 1]:
// f(r) = (1 − r)^3.3 + 2.8 r (1 − r)^2.7, g(r) = (1 − r)^2 + 0.4 r (1 − r)^3.7.
double yu_standish_f(double r);
double yu_standish_g(double r);

// Toufar: k_s(x) = 1 − (1 + 4x)/(1 + x)^4 with x = (y_f/φ_f)/(y_c(1 − φ_c)/φ_c) the bulk volume of
// the fines over the void volume of the coarse particles.
double toufar_ks(double x);
// Modified k_s (Goltermann et al. 1997): the straight line k_s = 0.3881·x/0.4753 for x < 0.4753.
double toufar_ks_modified(double x);
// Toufar's binary packing density
//   φ = 1/(y_f/φ_f + y_c/φ_c − y_c(1/φ_c − 1)·k_d·k_s),  k_d = (d_c − d_f)/(d_c + d_f),
// y_f + y_c = 1 (y_c = 1 − y_f), d_f ≤ d_c.
double toufar_binary(double phi_fine, double phi_coarse, double y_fine, double d_fine, double d_coarse, bool modified);

// CPM's actual packing density: the root φ in (0, min γ_i) of K = Σ (y_i/β_i)/(1/φ − 1/γ_i),
// by bisection on t = 1/φ − 1/γ_min between bounds that bracket it (monotone: each term falls
// with t). Returns min γ_i for K = ∞. y must sum to 1; all inputs of equal length.
double cpm_packing_density(const std::vector<double>& y, const std::vector<double>& beta,
                           const std::vector<double>& gamma, double compaction_index);

}  // namespace resos::models
