#include "kernels/contact_network.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

namespace resos::kernels {

namespace {

// Visits the list's overlapping pairs (i, j) at the current scale, with their entry k (sphere
// i owns entries [begin(i), end(i)) of the half list).
template <class F>
void for_each_contact(const SphereState& s, const NeighbourList& list, F&& f) {
  const std::int32_t* nb = list.neighbours();
  for (std::size_t i = 0; i < s.size(); ++i)
    for (std::size_t k = list.begin(i); k < list.end(i); ++k) {
      const auto j = static_cast<std::size_t>(nb[k]);
      const double dx = min_image(s.x[i] - s.x[j]), dy = min_image(s.y[i] - s.y[j]), dz = min_image(s.z[i] - s.z[j]);
      const double sigma = s.scale * (s.radius[i] + s.radius[j]);
      if (dx * dx + dy * dy + dz * dz < sigma * sigma) f(i, j, k);
    }
}

// One bit per entry of the half list: set where the pair overlaps at the current scale.
std::vector<std::uint64_t> contact_bits(const SphereState& s, const NeighbourList& list) {
  std::vector<std::uint64_t> bits((list.pairs() + 63) / 64, 0);
  for_each_contact(s, list, [&](std::size_t, std::size_t, std::size_t k) { bits[k / 64] |= std::uint64_t{1} << (k % 64); });
  return bits;
}

}  // namespace

ContactNetwork contact_network(const SphereState& s, const NeighbourList& list) {
  // Peeling in sweeps over the list (5 bytes per sphere and one bit per list entry; an
  // adjacency index would take ~40 bytes per sphere, more than the engine's own budget allows
  // at 10^6 spheres): the contacts are found once, then each sweep counts those among the
  // spheres still in and removes the spheres with fewer than 4, until none go.
  const std::size_t n = s.size();
  const std::vector<std::uint64_t> touching = contact_bits(s, list);
  const std::int32_t* nb = list.neighbours();
  std::vector<std::int32_t> z(n);
  std::vector<char> in(n, 1);
  ContactNetwork net;
  for (bool first = true;; first = false) {
    std::fill(z.begin(), z.end(), 0);
    std::size_t contacts = 0;
    for (std::size_t i = 0; i < n; ++i) {
      if (!in[i]) continue;
      for (std::size_t k = list.begin(i); k < list.end(i); ++k) {
        const auto j = static_cast<std::size_t>(nb[k]);
        if (((touching[k / 64] >> (k % 64)) & 1) && in[j]) { ++z[i]; ++z[j]; ++contacts; }
      }
    }
    if (first) net.contacts = contacts;
    bool removed = false;
    std::size_t spheres = 0;
    for (std::size_t i = 0; i < n; ++i) {
      if (!in[i]) continue;
      if (z[i] < 4) { in[i] = 0; removed = true; } else ++spheres;
    }
    if (!removed) {
      net.backbone_spheres = spheres;
      net.backbone_contacts = contacts;
      return net;
    }
  }
}

void kick_overlapping(SphereState& s, const NeighbourList& list, SplitMix& rng) {
  // A sphere with at most 3 contacts cannot be held stably; if it still overlaps it sits on a
  // saddle (a bridge between larger spheres) whose escape is slow: the transverse restoring
  // force is ∝ the overlap. Leaving the saddle takes a sideways step y with y²/(2R) ≈ h, so the
  // kick is y ≈ 2·R_i·sqrt(δ_i) (δ_i its largest overlap relative to the smaller diameter).
  const std::size_t n = s.size();
  std::vector<std::int32_t> z(n, 0);
  std::vector<double> worst(n, 0.0);
  for_each_contact(s, list, [&](std::size_t i, std::size_t j, std::size_t) {
    ++z[i]; ++z[j];
    const double dx = min_image(s.x[i] - s.x[j]), dy = min_image(s.y[i] - s.y[j]), dz = min_image(s.z[i] - s.z[j]);
    const double delta = (s.scale * (s.radius[i] + s.radius[j]) - std::sqrt(dx * dx + dy * dy + dz * dz)) /
                         (2.0 * s.scale * std::min(s.radius[i], s.radius[j]));
    worst[i] = std::max(worst[i], delta);
    worst[j] = std::max(worst[j], delta);
  });
  for (std::size_t i = 0; i < n; ++i) {
    if (z[i] == 0 || z[i] > 3) continue;
    const double a = s.scale * s.radius[i] * std::min(0.5, 2.0 * std::sqrt(worst[i]));
    const double dx = a * (2 * rng.uniform() - 1), dy = a * (2 * rng.uniform() - 1), dz = a * (2 * rng.uniform() - 1);
    s.x[i] += dx; s.x[i] -= std::floor(s.x[i]);
    s.y[i] += dy; s.y[i] -= std::floor(s.y[i]);
    s.z[i] += dz; s.z[i] -= std::floor(s.z[i]);
  }
}

}  // namespace resos::kernels
