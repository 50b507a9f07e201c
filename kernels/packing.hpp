#pragma once
// The packing engine's entry point (docs/engine.md): jam a sample of spheres in a periodic cube.
//
// The caller gives diameters (any unit); the engine places the spheres at random, then
// compresses and relaxes (FIRE) the soft-sphere overlap energy U = Σ w_ij (1 − r_ij/(R_i+R_j))²
// (w_ij the weighted contact law by default, forces.hpp), bisecting the density between
// overlap-free and jammed states until the gap is below `density_tolerance`. The result is the densest valid state reached (max relative overlap
// ≤ `max_relative_overlap`, checked by an independent pass), with the box edge in the
// diameters' unit, so the container volume is box_length³.
#include <cstdint>
#include <functional>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

namespace resos::kernels {

// A sample the engine cannot pack correctly: non-finite or non-positive diameters, N < 2,
// or spheres too large for the periodic box (R_i + R_j ≥ L/2). The message says what fits.
struct SampleError : std::invalid_argument {
  using std::invalid_argument::invalid_argument;
};

enum class Device { cpu, gpu, automatic };

// Contact law of the overlap energy (forces.hpp): weighted by the pair's effective radius
// (the default), or the plain U = Σ δ² (w = 1), kept for comparison.
enum class ContactLaw { weighted, plain };
inline const char* contact_law_name(ContactLaw law) { return law == ContactLaw::plain ? "plain" : "weighted"; }

// Annealed settle for broad samples (see PackingOptions::anneal).
enum class Anneal { automatic, on, off };
inline const char* anneal_name(Anneal a) { return a == Anneal::on ? "on" : a == Anneal::off ? "off" : "auto"; }

struct PackingProgress {
  const char* stage;            // "relax", "compress", "bisect", "verify"
  double packing_density;       // current φ
  double max_relative_overlap;  // current largest overlap / (R_i + R_j)
  double upper_bound;           // smallest jammed φ seen so far (0 if none yet)
  long steps;                   // minimiser steps so far
  double seconds;
};

struct PackingOptions {
  std::uint64_t seed = 1;
  int threads = 0;                      // 0: OpenMP's default
  double max_relative_overlap = 1e-4;   // validity: every pair overlaps less than this × (R_i+R_j)
  double density_tolerance = 5e-4;      // stop when (φ_jammed − φ_valid)/φ_valid is below this
  double initial_density = 0.70;        // φ of the random start (the quench)
  double compression_step = 3e-4;       // largest relative growth of φ per minimiser step
  double compression_overlap = 1e-2;    // growth holds the largest relative overlap near this
  long quench_steps = 1000;             // minimiser steps at the random start before growth control
  double refine_step = 2e-3;            // relative φ step of the refinement after the growth stage
  long refine_budget = 2000;            // minimiser steps of one refinement trial before it counts as jammed
  bool refine_warm_start = true;        // a refinement trial below a jammed one starts from its relaxed state (else from the densest valid one)
  // > 0: at a list trip, spheres that moved more than this share of their level's smallest skin
  // search again alone (NeighbourList::update_movers, CPU only); 0: full rebuilds only. The
  // densities agree with full rebuilds over seeds (docs/experiments.md, 2026-12-21).
  double list_mover_share = 0.25;
  // Annealed settle: growth holds the largest overlap near anneal_overlap, and the settle lowers
  // that bound by anneal_decay per step (down to anneal_floor, then by 1 % per step): a slow
  // deflation in which fines are squeezed into the voids of the coarse spheres while overlaps
  // still let them pass. Off by default (docs/experiments.md has the measurements).
  // automatic: on when the diameters' relative standard deviation is ≥ anneal_polydispersity.
  ContactLaw contact_law = ContactLaw::weighted;
  Anneal anneal = Anneal::off;
  double anneal_polydispersity = 0.05;
  double anneal_overlap = 5e-2;
  double anneal_decay = 0.9995;
  double anneal_floor = 1e-3;
  int max_kicks = 8;                    // refinement: kicks of a trial held by unstable force chains before it counts as jammed
  double jam_ratio = 1e-2;              // a trial is jammed once |ΣF| < jam_ratio·|pair forces|
  double target_density = 0;            // > 0: return at the first valid state with φ ≥ this
  long max_steps = 5'000'000;           // minimiser steps in all before giving up (error)
  Device device = Device::cpu;          // cpu | gpu (offload build with a GPU) | automatic (gpu if there is one)
  bool force_device_kernels = false;    // tests: the device kernels on the host (initial device)
  std::function<void(const PackingProgress&)> progress;  // called a few times a second at most
};

struct Packing {
  double box_length = 0;                // L, in the diameters' unit; container volume = L³
  std::vector<double> x, y, z;          // centres in [0, L), in the input order
  double packing_density = 0;           // Σ π/6 d³ / L³ of the returned state
  double upper_bound = 0;               // smallest φ found jammed (0 if stopped at target first)
  double max_relative_overlap = 0;      // from the independent verification pass
  bool reached_target = false;          // stopped early at target_density
  // The largest φ the protocol ever set (growth, trials). Below a target_density t, the run
  // never met t: the same call with target_density = t gives this very packing (MPI farm).
  double peak_density = 0;
  bool annealed = false;                // the annealed settle was used (PackingOptions::anneal)
  double polydispersity = 0;            // std(d)/mean(d) of the sample
  long steps = 0;                       // minimiser steps
  long neighbour_rebuilds = 0;
  long neighbour_updates = 0;           // partial list updates (list_mover_share > 0)
  double pairs_per_sphere = 0;          // Verlet list entries per sphere at the end
  int grid_levels = 0;                  // occupied levels of the hierarchical grid
  int threads = 1;
  double seconds = 0;
  std::string device = "cpu";           // where the kernels ran: "cpu" or "gpu (device N of M)"
  std::string device_note;              // why `automatic` ran where it did (empty otherwise)
  int num_devices = 0;                  // omp_get_num_devices() of the run
  bool ran_on_initial_device = true;    // omp_is_initial_device() inside a target region (true on the CPU)
  std::vector<std::string> warnings;    // e.g. d_max/L > 0.25 (finite-size effect)
};

// Accuracy presets of the protocol (bench/README.md has their time against error):
//   fast      growth + settle only (no refinement);
//   standard  + refinement steps of 0.2 % with bisection to 5e-4 (the default);
//   fine      longer quench, refinement steps of 0.1 %, bisection to 1e-4, slower anneal.
enum class Accuracy { fast, standard, fine };
void apply_accuracy(PackingOptions& options, Accuracy accuracy);

// Throws SampleError for samples that cannot be packed correctly.
Packing pack(std::span<const double> diameters, const PackingOptions& options);

// Independent check (its own neighbour search, no Verlet skin): the largest overlap
// (R_i + R_j − r_ij)/(R_i + R_j) over all pairs, ≤ 0 if none overlap.
double max_relative_overlap(std::span<const double> x, std::span<const double> y, std::span<const double> z,
                            std::span<const double> diameters, double box_length);

}  // namespace resos::kernels
