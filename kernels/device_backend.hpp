#pragma once
// The device backend of the engine (engine.hpp): OpenMP target regions over arrays resident
// on the device for the whole packing (docs/gpu.md). It supplies the loops; the per-sphere
// bodies are the CPU's (fire_kernels.hpp, forces.hpp). Only scalar sums come back per step;
// positions cross at list builds and at the ends of relaxations.
#include <vector>

#include "kernels/fire_kernels.hpp"
#include "kernels/forces_device.hpp"
#include "kernels/neighbour_list.hpp"
#include "kernels/packing_device.hpp"
#include "kernels/sphere_state.hpp"

namespace resos::kernels {

class DeviceBackend {
 public:
  // Maps the arrays of `s` (which must not be reallocated while this lives) to the plan's
  // device. On the host (initial device) the sums run in `threads` ranges — the CPU backend's
  // bits at that thread count — and serially; on a GPU in ranges of 64 spheres, in parallel.
  DeviceBackend(SphereState& s, const DevicePlan& plan, int threads);

  ForceSums forces(const SphereState& s, const NeighbourList&) { return forces_.compute(s); }
  // The power pass in forces_.chunks() ranges, combined in range order.
  FirePower power(const SphereState& s, const NeighbourList& list);
  void move(SphereState& s, const std::vector<GridLevel>& levels, const NeighbourList& list, const FireMove& m,
            std::vector<double>& level_disp);
  void displacement(const SphereState& s, const std::vector<GridLevel>& levels, const NeighbourList& list,
                    std::vector<double>& level_disp);
  void rest(SphereState& s);

  void state_to_device(const SphereState& s) { kernels::state_to_device(s, forces_.device()); }
  void positions_to_host(SphereState& s) { kernels::positions_to_host(s, forces_.device()); }
  // The list is built on the host from the device's positions, then uploaded.
  void before_list_build(SphereState& s);
  void after_list_build(const NeighbourList& list) { forces_.upload_list(list); }
  bool has_list() const { return forces_.has_list(); }

 private:
  DeviceResidency resident_;  // first in, last out: the force arrays' mappings go first
  DeviceForceField forces_;
};

}  // namespace resos::kernels
