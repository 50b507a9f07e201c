#include "kernels/contact_network.hpp"

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <memory>
#include <vector>

#include "kernels/parallel.hpp"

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

// A thread's share of the half list's entries [begin, end), cut on 64-entry boundaries so that
// each thread writes whole words of the contact bits, and the row its first entry lies in.
struct EntryRange {
  std::size_t row, begin, end;
};

std::vector<EntryRange> entry_ranges(const NeighbourList& list, int threads) {
  const std::size_t pairs = list.pairs();
  const std::vector<std::size_t>& offset = list.offsets();
  std::vector<EntryRange> ranges(static_cast<std::size_t>(threads));
  for (int t = 0; t < threads; ++t) {
    const auto cut = [&](int u) { return u == threads ? pairs : pairs * static_cast<std::size_t>(u) / static_cast<std::size_t>(threads) / 64 * 64; };
    const std::size_t begin = cut(t);
    // The last row starting at or before `begin`: the one holding it (empty rows start there too).
    const auto row = static_cast<std::size_t>(std::upper_bound(offset.begin(), offset.end(), begin) - offset.begin()) - 1;
    ranges[static_cast<std::size_t>(t)] = {row, begin, cut(t + 1)};
  }
  return ranges;
}

// Visits entries k of the range row by row: f(i, first, last) for each row i's entries in it.
template <class F>
void for_each_row_part(const NeighbourList& list, const EntryRange& r, F&& f) {
  for (std::size_t i = r.row; i < list.offsets().size() - 1 && list.begin(i) < r.end; ++i) {
    const std::size_t first = std::max(list.begin(i), r.begin), last = std::min(list.end(i), r.end);
    if (first < last) f(i, first, last);
  }
}

// One bit per entry of the half list: set where the pair overlaps at the current scale.
std::vector<std::uint64_t> contact_bits(const SphereState& s, const NeighbourList& list, const std::vector<EntryRange>& ranges) {
  std::vector<std::uint64_t> bits((list.pairs() + 63) / 64, 0);
  const std::int32_t* nb = list.neighbours();
  const int threads = static_cast<int>(ranges.size());
#pragma omp parallel num_threads(threads)
  for_each_row_part(list, ranges[static_cast<std::size_t>(omp_get_thread_num())], [&](std::size_t i, std::size_t first, std::size_t last) {
    for (std::size_t k = first; k < last; ++k) {
      const auto j = static_cast<std::size_t>(nb[k]);
      const double dx = min_image(s.x[i] - s.x[j]), dy = min_image(s.y[i] - s.y[j]), dz = min_image(s.z[i] - s.z[j]);
      const double sigma = s.scale * (s.radius[i] + s.radius[j]);
      if (dx * dx + dy * dy + dz * dz < sigma * sigma) bits[k / 64] |= std::uint64_t{1} << (k % 64);
    }
  });
  return bits;
}

// Counts of one peeling sweep, per thread (integers: their sum is the same on any thread count).
struct SweepCount {
  std::size_t contacts = 0, spheres = 0;
  bool removed = false;
};

}  // namespace

ContactNetwork contact_network(const SphereState& s, const NeighbourList& list, int threads) {
  // Peeling in sweeps over the list (n + T·n bytes and one bit per list entry; an adjacency
  // index would take ~40 bytes per sphere, more than the engine's own budget allows at 10^6
  // spheres): the contacts are found once, then each sweep counts those among the spheres still
  // in and removes the spheres with fewer than 4, until none go. Each thread counts its entries'
  // contacts per sphere into its own bytes, capped at 4 (only z < 4 matters: the capped sums
  // are below 4 exactly where the true count is).
  const std::size_t n = s.size();
  const std::vector<EntryRange> ranges = entry_ranges(list, threads);
  const std::vector<std::uint64_t> touching = contact_bits(s, list, ranges);
  const std::int32_t* nb = list.neighbours();
  const std::unique_ptr<std::uint8_t[]> z(new std::uint8_t[static_cast<std::size_t>(threads) * n]);  // zeroed at each sweep
  std::vector<std::uint8_t> in(n, 1);
  std::vector<SweepCount> count(static_cast<std::size_t>(threads));
  ContactNetwork net;
  for (bool first = true;; first = false) {
#pragma omp parallel num_threads(threads)
    {
      const auto t = static_cast<std::size_t>(omp_get_thread_num());
      std::uint8_t* mine = z.get() + t * n;
      std::fill(mine, mine + n, std::uint8_t{0});
      std::size_t contacts = 0;
      for_each_row_part(list, ranges[t], [&](std::size_t i, std::size_t first_k, std::size_t last_k) {
        if (!in[i]) return;
        for (std::size_t k = first_k; k < last_k; ++k) {
          const auto j = static_cast<std::size_t>(nb[k]);
          if (((touching[k / 64] >> (k % 64)) & 1) && in[j]) {
            mine[i] += mine[i] < 4;
            mine[j] += mine[j] < 4;
            ++contacts;
          }
        }
      });
#pragma omp barrier
      // Then each thread its static range of spheres: the capped counts summed, the spheres
      // with fewer than 4 removed.
      SweepCount c{contacts, 0, false};
      const IndexRange r = static_range(n, static_cast<int>(t), threads);
      for (std::size_t i = r.begin; i < r.end; ++i) {
        if (!in[i]) continue;
        unsigned zi = 0;
        for (std::size_t u = 0; u < static_cast<std::size_t>(threads); ++u) zi += z[u * n + i];
        if (zi < 4) {
          in[i] = 0;
          c.removed = true;
        } else {
          ++c.spheres;
        }
      }
      count[t] = c;
    }
    SweepCount all;
    for (const SweepCount& c : count) {
      all.contacts += c.contacts;
      all.spheres += c.spheres;
      all.removed = all.removed || c.removed;
    }
    if (first) net.contacts = all.contacts;
    if (!all.removed) {
      net.backbone_spheres = all.spheres;
      net.backbone_contacts = all.contacts;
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
