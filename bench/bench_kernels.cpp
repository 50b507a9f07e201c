// Pair-kernel throughput: pair evaluations per second per core on a jammed monodisperse
// packing (the engine's own state after `pack`), and the cost of one neighbour-list build.
//   bench_kernels [--n 100000] [--threads T] [--repeat 200]
#include <omp.h>

#include <chrono>
#include <cstdint>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "kernels/forces.hpp"
#include "kernels/neighbour_list.hpp"
#include "kernels/packing.hpp"
#include "kernels/sphere_state.hpp"

int main(int argc, char** argv) {
  std::size_t n = 100000;
  int threads = omp_get_max_threads(), repeat = 200;
  for (int a = 1; a + 1 < argc; a += 2) {
    const std::string k = argv[a], v = argv[a + 1];
    if (k == "--n") n = std::stoul(v);
    else if (k == "--threads") threads = std::stoi(v);
    else if (k == "--repeat") repeat = std::stoi(v);
  }
  using namespace resos::kernels;
  // A jammed state to measure on: pack once (fast preset).
  PackingOptions opt;
  opt.threads = threads;
  apply_accuracy(opt, Accuracy::fast);
  std::vector<double> d(n, 1.0);
  const Packing p = pack(d, opt);
  SphereState s;
  s.resize(n);
  s.scale = 1.0 / p.box_length;
  for (std::size_t i = 0; i < n; ++i) {
    s.x[i] = p.x[i] / p.box_length;
    s.y[i] = p.y[i] / p.box_length;
    s.z[i] = p.z[i] / p.box_length;
    s.radius[i] = 0.5;
    s.id[i] = static_cast<std::int32_t>(i);
  }
  std::vector<GridLevel> levels = make_levels(s.radius);
  NeighbourList list(0.2);
  // The engine's order (spatial_order): the packing returns the spheres in input order, whose
  // neighbours are anywhere in memory.
  spatial_order(s, levels, s.scale, list.skin_factor());
  const auto b0 = std::chrono::steady_clock::now();
  const int builds = 10;
  for (int b = 0; b < builds; ++b) list.build(s, levels, threads);
  const double build_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - b0).count() / builds;
  ForceField forces;
  forces.compute(s, list, threads);
  const auto t0 = std::chrono::steady_clock::now();
  double sink = 0;
  for (int r = 0; r < repeat; ++r) sink += forces.compute(s, list, threads).energy;
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() / repeat;
  const double pairs = static_cast<double>(list.pairs());
  std::printf("{\"n\":%zu,\"threads\":%d,\"phi\":%.5f,\"pairs\":%.0f,\"pairs_per_sphere\":%.2f,\"force_ms\":%.3f,"
              "\"pairs_per_second\":%.3e,\"pairs_per_second_per_core\":%.3e,\"build_ms\":%.2f,\"energy\":%.3e}\n",
              n, threads, p.packing_density, pairs, pairs / static_cast<double>(n), 1e3 * secs, pairs / secs,
              pairs / secs / threads, 1e3 * build_s, sink / repeat);
}
