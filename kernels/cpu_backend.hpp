#pragma once
// The CPU backend of the engine (engine.hpp): OpenMP threads over the list's ranges (each a slab
// of every level, NeighbourList::ranges), partial results combined in thread order, so the same
// thread count gives the same bits. It supplies the loops; the per-sphere bodies are in fire_kernels.hpp and forces.hpp.
#include <span>
#include <vector>

#include "kernels/fire_kernels.hpp"
#include "kernels/forces.hpp"
#include "kernels/neighbour_list.hpp"
#include "kernels/sphere_state.hpp"

namespace resos::kernels {

class CpuBackend {
 public:
  explicit CpuBackend(int threads) : threads_(threads) {}

  ForceSums forces(const SphereState& s, const NeighbourList& list) { return forces_.compute(s, list, threads_); }
  FirePower power(const SphereState& s, const NeighbourList& list);
  // level_disp[q] ← the largest displacement in level q since the list build.
  void move(SphereState& s, const std::vector<GridLevel>& levels, const NeighbourList& list, const FireMove& m,
            std::vector<double>& level_disp);
  void displacement(const SphereState& s, const std::vector<GridLevel>& levels, const NeighbourList& list,
                    std::vector<double>& level_disp);
  void rest(SphereState& s);
  // The force evaluation's phases timed into *t (benchmarks; nullptr: not timed).
  void time_force_phases(ForcePhaseTimes* t) { forces_.time_phases(t); }

  // The state lives on the host: nothing to copy, the list is always there.
  void state_to_device(const SphereState&) {}
  void positions_to_host(SphereState&) {}
  void before_list_build(SphereState&) {}
  void after_list_build(const NeighbourList&) {}
  bool has_list() const { return true; }

 private:
  // Thread t's spheres in the FIRE passes: the list's ranges for t, or a static range of [0, n)
  // while no list fits the state.
  std::span<const IndexRange> spheres_of(const NeighbourList& list, std::size_t n, int t);
  // level_disp[q]: the largest body(i) over level q, each thread over spheres_of(list, n, t).
  template <class Body>
  void level_max(const NeighbourList& list, std::size_t n, const std::vector<GridLevel>& levels, std::vector<double>& level_disp,
                 Body body);
  // level_disp[q] = sqrt(max over ranges of their squared displacement in level q).
  void combine_level_max(std::vector<double>& level_disp) const;

  int threads_;
  ForceField forces_;
  std::vector<double> range_disp_;  // per range, per level: squared displacement
  std::vector<FirePower> range_power_;
  std::vector<IndexRange> fallback_;  // per thread: its static range, for spheres_of without a list
};

}  // namespace resos::kernels
