#include "kernels/engine.hpp"

#include <algorithm>
#include <utility>

#include "kernels/initial_placement.hpp"

namespace resos::kernels {

Engine::Engine(SphereState state, int threads, const DevicePlan& plan, double skin_factor)
    : threads_(threads), s_(std::move(state)), levels_(make_levels(s_.radius)), list_(skin_factor),
      level_disp_(levels_.size(), 0.0), backend_(std::in_place_type<CpuBackend>, threads) {
  if (plan.device_kernels) backend_.emplace<DeviceBackend>(s_, plan, threads);
}

void Engine::place(SplitMix& rng) {
  place_spheres(s_, levels_, rng);
  visit([&](auto& b) { b.state_to_device(s_); });
}

void Engine::reorder() {
  // The list goes first, so that the reordering's copies reuse its memory.
  list_.invalidate();
  spatial_order(s_, levels_, s_.scale, list_.skin_factor());
  visit([&](auto& b) { b.state_to_device(s_); });
}

void Engine::build_list() {
  visit([&](auto& b) { b.before_list_build(s_); });
  list_.build(s_, levels_, threads_);
  visit([&](auto& b) { b.after_list_build(list_); });
  std::fill(level_disp_.begin(), level_disp_.end(), 0.0);
}

void Engine::start_relax() {
  // The host may have moved, reordered or restored spheres since the last relaxation.
  visit([&](auto& b) {
    b.state_to_device(s_);
    b.rest(s_);
  });
  std::fill(level_disp_.begin(), level_disp_.end(), 0.0);
  bool rebuild = !list_.built_for(s_.size()) || list_.needs_rebuild(level_disp_, s_.scale, levels_);
  if (!visit([](auto& b) { return b.has_list(); })) rebuild = true;
  if (!rebuild) {
    // Displacements since the last build are measured, not assumed zero.
    visit([&](auto& b) { b.displacement(s_, levels_, list_, level_disp_); });
    rebuild = list_.needs_rebuild(level_disp_, s_.scale, levels_);
  }
  if (rebuild) build_list();
}

void Engine::move(const FireMove& m) {
  visit([&](auto& b) { b.move(s_, levels_, list_, m, level_disp_); });
  if (!list_.needs_rebuild(level_disp_, s_.scale, levels_)) return;
  // The fastest few search again on the host; the device path rebuilds in full (its copies of
  // the list are uploaded at builds).
  if (std::holds_alternative<CpuBackend>(backend_) && list_.update_movers(s_, levels_, threads_)) return;
  build_list();
}

}  // namespace resos::kernels
