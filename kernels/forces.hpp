#pragma once
// Overlap forces over the Verlet half list (each pair computed once). Threads own a range of
// every level (NeighbourList::ranges, balanced by pair count); each writes its own spheres in the
// output and the other threads' spheres in a private buffer, added to the output afterwards:
// race-free and bit-reproducible for a given thread count (OpenMM's scheme).
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "kernels/neighbour_list.hpp"
#include "kernels/parallel.hpp"
#include "kernels/sphere_state.hpp"

namespace resos::kernels {

// Sphere i's share of one evaluation, side by side so that a pair's scatter touches one record
// (32 bytes, one cache line) per sphere rather than four arrays: F_i and its contact stiffness
// m_i = Σ_contacts 2w_ij/σ_ij², the diagonal of the overlap energy's Hessian (FIRE's preconditioner).
struct alignas(32) ForceRecord {
  double fx = 0, fy = 0, fz = 0, km = 0;
};

// One component of each record, copied (tests and diagnostics): component(f, &ForceRecord::fx).
inline std::vector<double> component(const std::vector<ForceRecord>& f, double ForceRecord::*c) {
  std::vector<double> out(f.size());
  for (std::size_t i = 0; i < f.size(); ++i) out[i] = f[i].*c;
  return out;
}

struct ForceSums {
  double energy = 0;          // U = Σ_pairs w_ij (1 − r/σ)²
  double max_overlap = 0;     // max_pairs (1 − r/σ)
  double pair_force2 = 0;     // Σ_pairs |f_ij|², scale of the forces for the jamming test
};

// The overlap law of one pair (i, j) (docs/engine.md, "Requirements"), from d = x_i − x_j wrapped to the minimum
// image and σ = R_i + R_j: with δ = max(0, 1 − r/σ) the relative overlap and w_ij the pair's
// weight, U_ij = w_ij·δ², F_i = 2·w_ij·δ/(σ r)·d = −F_j, and the contact stiffness 2·w_ij/σ².
// Written once for the CPU and device kernels.
struct PairForce {
  double fx, fy, fz;  // force on i
  double stiffness;   // 2w/σ² in contact, else 0
  double delta;       // relative overlap δ = 1 − r/σ (0 if apart)
  double f;           // |F| = 2wδ/σ
  double energy;      // U_ij = w·δ²
};

inline PairForce overlap_pair(double dx, double dy, double dz, double sigma, double weight = 1.0) {
  dx -= std::floor(dx + 0.5);  // minimum image in the unit cube
  dy -= std::floor(dy + 0.5);
  dz -= std::floor(dz + 0.5);
  const double r = std::sqrt(dx * dx + dy * dy + dz * dz);
  const double delta = std::max(0.0, sigma - r) / sigma;
  const double f = 2.0 * weight * delta / sigma;
  const double c = r > 0.0 ? f / r : 0.0;
  return {c * dx, c * dy, c * dz, delta > 0.0 ? 2.0 * weight / (sigma * sigma) : 0.0, delta, f, weight * delta * delta};
}

// The pair weight w_ij = R*_ij·σ_ij² / (2 r_c³), R* = r_i r_j/(r_i + r_j) the pair's effective
// radius and r_c the reference radius (SphereState::contact_radius): a harmonic contact whose
// stiffness grows with the effective radius, |F| = 2w δ/σ ∝ R*·h for an overlap depth h.
// Under a pressure p a sphere of radius r carries forces ∝ p r², so every pair deforms by about
// the same relative amount, h/R* ∝ p, whatever its size, so the growth control, which watches
// the largest δ, sees the whole packing (docs/engine.md, "Forces"; the plain law's failure on
// broad samples is in docs/experiments.md). Equal spheres of radius r_c have w = 1.
// inv_contact_radius3 = 1/r_c³, or 0 for the plain law (w = 1).
inline double pair_weight(double ri, double rj, double inv_contact_radius3) {
  return inv_contact_radius3 > 0.0 ? 0.5 * ri * rj * (ri + rj) * inv_contact_radius3 : 1.0;
}

inline double inverse_cube(double contact_radius) {
  return contact_radius > 0.0 ? 1.0 / (contact_radius * contact_radius * contact_radius) : 0.0;
}

// CPU seconds thread 0 spent in the phases of ForceField::compute, summed over calls (the
// benchmarks' breakdown of a step: bench_kernels --breakdown; waiting threads spin).
struct ForcePhaseTimes {
  double zero = 0;    // the output zeroed
  double pairs = 0;   // thread 0's pairs (pair law and scatter)
  double wait = 0;    // waiting for the other threads' pairs
  double reduce = 0;  // the private buffers added into the output
  long calls = 0;
};

class ForceField {
 public:
  // Computes F and the stiffness into records() (resized to N) and returns the sums.
  ForceSums compute(const SphereState& s, const NeighbourList& list, int threads);
  const std::vector<ForceRecord>& records() const { return f_; }
  // Copies of one component of the records (tests and diagnostics).
  std::vector<double> fx() const { return component(f_, &ForceRecord::fx); }
  std::vector<double> fy() const { return component(f_, &ForceRecord::fy); }
  std::vector<double> fz() const { return component(f_, &ForceRecord::fz); }
  std::vector<double> stiffness() const { return component(f_, &ForceRecord::km); }
  // Times of the phases accumulate into *t from now on (nullptr: not timed).
  void time_phases(ForcePhaseTimes* t) { times_ = t; }
  // Spheres the reduction reads for this list on this many threads: the blocks of other
  // threads' spheres that each thread's pairs reach (the benchmarks' byte model).
  static std::size_t reduced_spheres(const NeighbourList& list, std::size_t n, int threads);
  // Spheres held by the threads' buffers together (32 B each), as sized at the last evaluation.
  std::size_t buffered_spheres() const {
    std::size_t total = 0;
    for (const auto& b : buffer_) total += b.size();
    return total;
  }

 private:
  // The output, the records and each thread's buffer sized for this list (its touched blocks).
  void size_buffers(const NeighbourList& list, std::size_t n, int threads);
  // Thread t's own spheres of the output zeroed.
  void zero_own(const NeighbourList& list, int t);
  // Thread t's pairs: its own spheres into the output, the other threads' into its buffer; its sums.
  ForceSums accumulate(const SphereState& s, const NeighbourList& list, int t);
  // The rows of `rows` (one of thread t's ranges), a block of pairs at a time; own(j) tells
  // whether neighbour j is the thread's (written in the output) or not (in its buffer).
  template <class Own>
  ForceSums accumulate_rows(const SphereState& s, const NeighbourList& list, IndexRange rows, int t, Own own, ForceSums sums);
  void zero_output(std::size_t i0, std::size_t i1);  // the records [i0, i1)
  // Thread t's share of the blocks: the buffers added into the output, in thread order (only
  // the blocks each can have written: NeighbourList::touched).
  void reduce_buffers(const NeighbourList& list, int t, int threads);
  // Adds thread 0's phase boundaries clock[0..3] and the end of the reduction to *times_.
  void record_phases(const double* clock, double end);

  std::vector<ForceRecord> f_;
  // Per-thread buffers for the other threads' spheres (a thread writes its own in f_ directly):
  // thread t's holds the blocks its pairs reach there (NeighbourList::touched), one after the
  // other (32 B a sphere; empty on one thread). Sphere j of block b is record j of
  // block_base_[t][b], an address as an integer (it points outside the buffer; 0 for a block
  // not held).
  std::vector<std::vector<ForceRecord>> buffer_;
  std::vector<std::vector<std::uintptr_t>> block_base_;
  // The record that holds sphere j in the buffer whose block bases are `base` (j's block held).
  static ForceRecord* held(const std::uintptr_t* base, std::size_t j) {
    return reinterpret_cast<ForceRecord*>(base[j / NeighbourList::force_block]) + j;
  }
  std::vector<ForceSums> part_;  // per-thread sums of one evaluation
  ForcePhaseTimes* times_ = nullptr;
};

}  // namespace resos::kernels
