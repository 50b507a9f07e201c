#include "kernels/contact_network.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

namespace resos::kernels {

namespace {

// Visits the list's overlapping pairs (i, j) at the current scale.
template <class F>
void for_each_contact(const SphereState& s, const NeighbourList& list, F&& f) {
  const std::int32_t* own = list.owners();
  const std::int32_t* nb = list.neighbours();
  for (std::size_t k = 0; k < list.pairs(); ++k) {
    const auto i = static_cast<std::size_t>(own[k]), j = static_cast<std::size_t>(nb[k]);
    const double dx = min_image(s.x[i] - s.x[j]), dy = min_image(s.y[i] - s.y[j]), dz = min_image(s.z[i] - s.z[j]);
    const double sigma = s.scale * (s.radius[i] + s.radius[j]);
    if (dx * dx + dy * dy + dz * dz < sigma * sigma) f(i, j);
  }
}

}  // namespace

ContactNetwork contact_network(const SphereState& s, const NeighbourList& list) {
  const std::size_t n = s.size();
  std::vector<std::int32_t> z(n, 0);
  std::vector<std::size_t> offset(n + 1, 0);
  ContactNetwork net;
  for_each_contact(s, list, [&](std::size_t i, std::size_t j) { ++z[i]; ++z[j]; ++net.contacts; });
  // Adjacency (CSR) for the peeling of rattlers.
  for (std::size_t i = 0; i < n; ++i) offset[i + 1] = offset[i] + static_cast<std::size_t>(z[i]);
  std::vector<std::int32_t> adj(offset[n]);
  std::vector<std::size_t> fill(offset.begin(), offset.end() - 1);
  for_each_contact(s, list, [&](std::size_t i, std::size_t j) {
    adj[fill[i]++] = static_cast<std::int32_t>(j);
    adj[fill[j]++] = static_cast<std::int32_t>(i);
  });
  std::vector<char> removed(n, 0);
  std::vector<std::size_t> stack;
  for (std::size_t i = 0; i < n; ++i)
    if (z[i] < 4) { removed[i] = 1; stack.push_back(i); }
  while (!stack.empty()) {
    const std::size_t i = stack.back();
    stack.pop_back();
    for (std::size_t e = offset[i]; e < offset[i + 1]; ++e) {
      const auto j = static_cast<std::size_t>(adj[e]);
      if (!removed[j] && --z[j] < 4) { removed[j] = 1; stack.push_back(j); }
    }
  }
  std::size_t ends = 0;
  for (std::size_t i = 0; i < n; ++i)
    if (!removed[i]) { ++net.backbone_spheres; ends += static_cast<std::size_t>(z[i]); }
  net.backbone_contacts = ends / 2;
  return net;
}

void kick_overlapping(SphereState& s, const NeighbourList& list, double amplitude, SplitMix& rng) {
  // A sphere with at most 3 contacts cannot be held stably; if it still overlaps it sits on a
  // saddle (a bridge between larger spheres) whose escape is slow: the transverse restoring
  // force is ∝ the overlap. Leaving the saddle takes a sideways step y with y²/(2R) ≈ h, so the
  // kick is y ≈ 2·R_i·sqrt(δ_i) (δ_i its largest overlap relative to the smaller diameter).
  const std::size_t n = s.size();
  std::vector<std::int32_t> z(n, 0);
  std::vector<double> worst(n, 0.0);
  for_each_contact(s, list, [&](std::size_t i, std::size_t j) {
    ++z[i]; ++z[j];
    const double dx = min_image(s.x[i] - s.x[j]), dy = min_image(s.y[i] - s.y[j]), dz = min_image(s.z[i] - s.z[j]);
    const double delta = (s.scale * (s.radius[i] + s.radius[j]) - std::sqrt(dx * dx + dy * dy + dz * dz)) /
                         (2.0 * s.scale * std::min(s.radius[i], s.radius[j]));
    worst[i] = std::max(worst[i], delta);
    worst[j] = std::max(worst[j], delta);
  });
  for (std::size_t i = 0; i < n; ++i) {
    if (z[i] == 0 || z[i] > 3) continue;
    const double a = s.scale * s.radius[i] * std::min(0.5, amplitude * 2.0 * std::sqrt(worst[i]));
    const double dx = a * (2 * rng.uniform() - 1), dy = a * (2 * rng.uniform() - 1), dz = a * (2 * rng.uniform() - 1);
    s.x[i] += dx; s.x[i] -= std::floor(s.x[i]);
    s.y[i] += dy; s.y[i] -= std::floor(s.y[i]);
    s.z[i] += dz; s.z[i] -= std::floor(s.z[i]);
  }
}

}  // namespace resos::kernels
