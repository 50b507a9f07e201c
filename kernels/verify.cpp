// Independent validity pass (docs/engine.md, "Requirements"): its own neighbour search (bands
// of factor 4 in diameter, each a uniform grid without skin, against the engine's factor-2
// levels with Verlet skins), brute force up to 4000 spheres, no state shared with the minimiser.
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "kernels/packing.hpp"

namespace resos::kernels {

namespace {

inline double wrap_diff(double d, double L) { return d - L * std::nearbyint(d / L); }

// (R_i + R_j − r_ij)/(R_i + R_j) of one pair in the periodic box of edge L.
struct PairOverlap {
  std::span<const double> x, y, z, d;
  double L;
  double operator()(std::size_t i, std::size_t j) const {
    const double dx = wrap_diff(x[i] - x[j], L), dy = wrap_diff(y[i] - y[j], L), dz = wrap_diff(z[i] - z[j], L);
    const double sigma = 0.5 * (d[i] + d[j]);
    return (sigma - std::sqrt(dx * dx + dy * dy + dz * dz)) / sigma;
  }
};

// Bands of diameters a factor 4 apart (band 0 the largest), each with a uniform periodic grid
// of cells at least its largest diameter (sparse bands no more than ~4 cells per sphere).
struct Band {
  double d_max = 0;
  int cells = 1;
  std::vector<std::uint32_t> cell_start, members;
};

struct BandGrid {
  double L;
  std::vector<int> band_of;
  std::vector<Band> band;
  double wrapped(double u) const { return u - L * std::floor(u / L); }
  int cell_index(double w, int m) const { return std::clamp(static_cast<int>(w / (L / m)), 0, m - 1); }
};

BandGrid make_band_grid(std::span<const double> x, std::span<const double> y, std::span<const double> z,
                        std::span<const double> diameters, double L) {
  const std::size_t n = diameters.size();
  BandGrid g{L, std::vector<int>(n), {}};
  const double d_top = *std::max_element(diameters.begin(), diameters.end());
  int bands = 1;
  for (std::size_t i = 0; i < n; ++i) {
    g.band_of[i] = static_cast<int>(std::floor(0.5 * std::log2(d_top / diameters[i])));
    bands = std::max(bands, g.band_of[i] + 1);
  }
  g.band.resize(static_cast<std::size_t>(bands));
  std::vector<std::size_t> count(static_cast<std::size_t>(bands), 0);
  for (std::size_t i = 0; i < n; ++i) {
    Band& b = g.band[static_cast<std::size_t>(g.band_of[i])];
    b.d_max = std::max(b.d_max, diameters[i]);
    ++count[static_cast<std::size_t>(g.band_of[i])];
  }
  for (std::size_t k = 0; k < g.band.size(); ++k) {
    Band& b = g.band[k];
    if (count[k] == 0) continue;
    const int by_size = std::max(1, static_cast<int>(std::floor(L / b.d_max)));
    b.cells = std::min(by_size, std::max(1, static_cast<int>(std::cbrt(4.0 * static_cast<double>(count[k]) + 27.0))));
    const std::size_t m = static_cast<std::size_t>(b.cells);
    b.cell_start.assign(m * m * m + 1, 0);
  }
  // Counting sort of the spheres by cell within their band.
  std::vector<std::uint32_t> cell(n);
  for (std::size_t i = 0; i < n; ++i) {
    Band& b = g.band[static_cast<std::size_t>(g.band_of[i])];
    const int m = b.cells;
    const auto c = static_cast<std::size_t>((g.cell_index(g.wrapped(x[i]), m) * m + g.cell_index(g.wrapped(y[i]), m)) * m +
                                            g.cell_index(g.wrapped(z[i]), m));
    cell[i] = static_cast<std::uint32_t>(c);
    ++b.cell_start[c + 1];
  }
  for (Band& b : g.band) {
    for (std::size_t c = 1; c < b.cell_start.size(); ++c) b.cell_start[c] += b.cell_start[c - 1];
    b.members.resize(b.cell_start.empty() ? 0 : b.cell_start.back());
  }
  std::vector<std::vector<std::uint32_t>> fill(g.band.size());
  for (std::size_t k = 0; k < g.band.size(); ++k) fill[k] = g.band[k].cell_start;
  for (std::size_t i = 0; i < n; ++i) {
    const auto k = static_cast<std::size_t>(g.band_of[i]);
    g.band[k].members[fill[k][cell[i]]++] = static_cast<std::uint32_t>(i);
  }
  return g;
}

// The largest overlap of sphere i with the spheres of its own band (j > i) and of every band
// of larger spheres, over the cells within R_i + R_max,b.
double worst_for(const BandGrid& g, const PairOverlap& overlap, std::size_t i) {
  const double u[3] = {g.wrapped(overlap.x[i]), g.wrapped(overlap.y[i]), g.wrapped(overlap.z[i])};
  double worst = -1.0;
  for (int k = 0; k <= g.band_of[i]; ++k) {
    const Band& b = g.band[static_cast<std::size_t>(k)];
    if (b.members.empty()) continue;
    const int m = b.cells;
    const double edge = g.L / m, reach = 0.5 * (overlap.d[i] + b.d_max);
    int lo[3], span[3];
    for (int a = 0; a < 3; ++a) {
      lo[a] = static_cast<int>(std::floor((u[a] - reach) / edge));
      span[a] = std::min(static_cast<int>(std::floor((u[a] + reach) / edge)) - lo[a] + 1, m);
    }
    const bool same = k == g.band_of[i];
    const auto wrap = [m](int v) { return ((v % m) + m) % m; };
    for (int a = 0; a < span[0]; ++a)
      for (int c = 0; c < span[1]; ++c)
        for (int e = 0; e < span[2]; ++e) {
          const auto q = static_cast<std::size_t>((wrap(lo[0] + a) * m + wrap(lo[1] + c)) * m + wrap(lo[2] + e));
          for (std::uint32_t t = b.cell_start[q]; t < b.cell_start[q + 1]; ++t) {
            const std::size_t j = b.members[t];
            if (same && j <= i) continue;
            worst = std::max(worst, overlap(i, j));
          }
        }
  }
  return worst;
}

}  // namespace

double max_relative_overlap(std::span<const double> x, std::span<const double> y, std::span<const double> z,
                            std::span<const double> diameters, double L) {
  const std::size_t n = diameters.size();
  if (n < 2) return -1.0;
  const PairOverlap overlap{x, y, z, diameters, L};
  double worst = -1.0;
  if (n <= 4000) {
    // Brute force over all pairs.
#pragma omp parallel for schedule(dynamic, 64) reduction(max : worst)
    for (std::size_t i = 0; i < n; ++i)
      for (std::size_t j = i + 1; j < n; ++j) worst = std::max(worst, overlap(i, j));
    return worst;
  }
  const BandGrid grid = make_band_grid(x, y, z, diameters, L);
#pragma omp parallel for schedule(dynamic, 256) reduction(max : worst)
  for (std::size_t i = 0; i < n; ++i) worst = std::max(worst, worst_for(grid, overlap, i));
  return worst;
}

}  // namespace resos::kernels
