#pragma once
// The packing engine's state and kernels: the spheres (structure of arrays), their grid levels,
// the Verlet list, the per-level displacements since its build, and the backend that runs the
// loops (CPU threads, or OpenMP target regions on a device). The minimiser (fire.hpp) and the
// jamming protocol (protocol.hpp) work on an Engine; nothing above it sees levels or backends.
#include <variant>
#include <vector>

#include "kernels/cpu_backend.hpp"
#include "kernels/device_backend.hpp"
#include "kernels/neighbour_list.hpp"
#include "kernels/packing_device.hpp"
#include "kernels/random.hpp"
#include "kernels/sphere_state.hpp"

namespace resos::kernels {

class Engine {
  // The backend's implementation of a kernel: each backend supplies the same loops.
  template <class F>
  decltype(auto) visit(F&& f) { return std::visit(std::forward<F>(f), backend_); }

 public:
  // `state`: the caller's radii sorted ascending (grid levels are contiguous ranges;
  // make_levels throws std::invalid_argument otherwise), with ids and scale set. The plan
  // picks the backend (plan_device); the arrays are mapped to the device for the engine's
  // lifetime.
  Engine(SphereState state, int threads, const DevicePlan& plan, double skin_factor = 0.2);
  Engine(const Engine&) = delete;
  Engine& operator=(const Engine&) = delete;

  SphereState& state() { return s_; }
  const SphereState& state() const { return s_; }
  const std::vector<GridLevel>& levels() const { return levels_; }
  const NeighbourList& list() const { return list_; }
  int threads() const { return threads_; }
  // Partial list updates at a trip (NeighbourList::update_movers): 0 turns them off.
  void set_list_mover_share(double share) { list_.set_mover_share(share); }

  // The random start at the current scale (initial_placement.hpp).
  void place(SplitMix& rng);
  // Spheres ordered by cell within each level (cache locality); the list is rebuilt next.
  void reorder();

  // The start of a relaxation: host changes to the device, velocities to zero, and the list
  // rebuilt if the moves since its build (or the growth) may have closed a gap.
  void start_relax();
  // The end of one: positions back to the host (snapshots, contact network, kicks).
  void end_relax() { visit([&](auto& b) { b.positions_to_host(s_); }); }

  // The kernels of one minimiser step.
  ForceSums forces() { return visit([&](auto& b) { return b.forces(s_, list_); }); }
  FirePower power() { return visit([&](auto& b) { return b.power(s_, list_); }); }
  // The move pass, then a list rebuild if some pair of levels may have missed a contact.
  void move(const FireMove& m);

 private:
  void build_list();

  int threads_;
  SphereState s_;
  std::vector<GridLevel> levels_;
  NeighbourList list_;
  std::vector<double> level_disp_;  // largest displacement per level since the list build
  // Last: the device mappings go before the host arrays they are keyed by.
  std::variant<CpuBackend, DeviceBackend> backend_;
};

}  // namespace resos::kernels
