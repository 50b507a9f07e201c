// Pair-kernel throughput: pair evaluations per second per core on a jammed packing (the
// engine's own state after `pack`), and the cost of one neighbour-list build.
//   bench_kernels [--n 100000] [--threads T] [--repeat 200] [--ratio R] [--target PHI]
//                 [--breakdown STEPS] [--movers SHARE] [--stream N] [--latency ROUNDS]
// --ratio R: log-uniform diameters on [1/R, 1] (number ∝ 1/d) instead of equal spheres.
// --target PHI [--phi0 PHI0]: the state is the first valid one at φ ≥ PHI, from a random start
//   at PHI0 (default 0.70): a cheaper state than a jammed one.
// --breakdown STEPS: one minimiser step taken apart (bench/README.md, "The step at 10^6"):
//   STEPS steps of a growth driven like the protocol's (list builds included), then each
//   kernel alone on the state it reached, with the bytes it moves; --movers SHARE: the growth's
//   partial list updates (PackingOptions::list_mover_share, the protocol's 0.25 by default; 0:
//   full builds only); --stream N (10^8, 0: none):
//   copy and triad over N doubles at 1 and T threads, the machine's attainable bandwidth.
// --latency ROUNDS (0: none): the time one cache line takes from one of the pool's threads to
//   another (two threads hand a counter back and forth ROUNDS times): what a pair loop pays for
//   each neighbour that the other thread wrote last (bench/README.md, session 30).
#include <omp.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <numbers>
#include <string>
#include <vector>

#include "kernels/cpu_backend.hpp"
#include "kernels/engine.hpp"
#include "kernels/fire.hpp"
#include "kernels/forces.hpp"
#include "kernels/neighbour_list.hpp"
#include "kernels/packing.hpp"
#include "kernels/sphere_state.hpp"

namespace {

using namespace resos::kernels;
using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }
// CPU seconds of the process (all threads) since c0: on a loaded machine, what preemption does not inflate.
double cpu_since(std::clock_t c0) { return static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC; }

struct Options {
  std::size_t n = 100000;
  int threads = omp_get_max_threads(), repeat = 200;
  double ratio = 1.0, target = 0.0, phi0 = 0.0;
  long breakdown = 0;
  double movers = PackingOptions{}.list_mover_share;
  std::size_t stream = 100000000;
  long latency = 0;
};

// A jammed state (fast preset) in the engine's units: unit cube, radii ascending, spatial order.
SphereState jammed_state(const Options& o, double& phi) {
  PackingOptions opt;
  opt.threads = o.threads;
  apply_accuracy(opt, Accuracy::fast);
  opt.target_density = o.target;
  if (o.phi0 > 0) opt.initial_density = o.phi0;
  std::vector<double> d(o.n, 1.0);
  for (std::size_t i = 0; i < o.n && o.ratio > 1.0; ++i)  // stratified log-uniform, ascending
    d[i] = std::pow(o.ratio, (static_cast<double>(i) + 0.5) / static_cast<double>(o.n)) / o.ratio;
  const Packing p = pack(d, opt);
  phi = p.packing_density;
  SphereState s;
  s.resize(o.n);
  s.scale = 1.0 / p.box_length;
  for (std::size_t i = 0; i < o.n; ++i) {
    s.x[i] = p.x[i] / p.box_length;
    s.y[i] = p.y[i] / p.box_length;
    s.z[i] = p.z[i] / p.box_length;
    s.radius[i] = 0.5 * d[i];
    s.id[i] = static_cast<std::int32_t>(i);
  }
  s.contact_radius = s.radius.back();  // the weighted law's r_c, as the protocol sets it
  return s;
}

// Best-of-5 copy (16 B per element) and triad (24 B) rates in GB/s over n doubles.
struct Bandwidth {
  double copy = 0, triad = 0;
};

Bandwidth stream_bandwidth(std::size_t n, int threads) {
  std::vector<double> a(n), b(n, 1.0), c(n, 2.0);
  Bandwidth best;
  for (int rep = 0; rep < 5; ++rep) {
    auto t0 = Clock::now();
#pragma omp parallel for simd schedule(static) num_threads(threads)
    for (std::size_t i = 0; i < n; ++i) a[i] = b[i];
    best.copy = std::max(best.copy, 16e-9 * static_cast<double>(n) / seconds_since(t0));
    t0 = Clock::now();
#pragma omp parallel for simd schedule(static) num_threads(threads)
    for (std::size_t i = 0; i < n; ++i) a[i] = b[i] + 3.0 * c[i];
    best.triad = std::max(best.triad, 24e-9 * static_cast<double>(n) / seconds_since(t0));
  }
  if (a[n / 2] != 7.0) std::printf("stream: wrong result\n");
  return best;
}

// One-way core-to-core latency, ns: two of the pool's threads hand a counter on through one
// cache line, each waiting for the other's value before it writes the next, `rounds` times.
double handover_ns(long rounds) {
  alignas(64) std::atomic<long> turn{0};
  Clock::time_point t0;
#pragma omp parallel num_threads(2)
  {
    const long me = omp_get_thread_num();
#pragma omp barrier
    if (me == 0) t0 = Clock::now();
    for (long v = me; v < 2 * rounds; v += 2) {
      while (turn.load(std::memory_order_acquire) != v) {
      }
      turn.store(v + 1, std::memory_order_release);
    }
  }
  return 1e9 * seconds_since(t0) / (2.0 * static_cast<double>(rounds));
}

// Milliseconds per call of each kernel of a step alone, repeated on the same state: the
// process's CPU time divided by the threads (equal to the wall time on an idle machine).
struct KernelTimes {
  ForcePhaseTimes force;
  double force_ms = 0, power_ms = 0, move_ms = 0;
};

KernelTimes time_kernels(SphereState s, const std::vector<GridLevel>& levels, const NeighbourList& list, int threads,
                         int repeat) {
  CpuBackend cpu(threads);
  KernelTimes k;
  cpu.forces(s, list);
  cpu.time_force_phases(&k.force);
  std::vector<double> disp(levels.size(), 0.0);
  const FireMove still{0.0, 0.0, 1.0, 1.0, 0.0};  // every array read and written, nothing moves
  auto c0 = std::clock();
  for (int r = 0; r < repeat; ++r) cpu.forces(s, list);
  k.force_ms = 1e3 * cpu_since(c0) / repeat / threads;
  c0 = std::clock();
  double sink = 0;
  for (int r = 0; r < repeat; ++r) sink += cpu.power(s, list).ff;
  k.power_ms = 1e3 * cpu_since(c0) / repeat / threads;
  c0 = std::clock();
  for (int r = 0; r < repeat; ++r) cpu.move(s, levels, list, still, disp);
  k.move_ms = 1e3 * cpu_since(c0) / repeat / threads;
  if (!(sink >= 0)) std::printf("power: not finite\n");
  return k;
}

// List entries whose pair overlaps (δ > 0): the pairs with a force.
std::size_t contacts(const SphereState& s, const NeighbourList& list) {
  std::size_t c = 0;
  const double inv_rc3 = inverse_cube(s.contact_radius);
  for (std::size_t i = 0; i < s.size(); ++i)
    for (std::size_t k = list.begin(i); k < list.end(i); ++k) {
      const auto j = static_cast<std::size_t>(list.neighbours()[k]);
      const PairForce q = overlap_pair(s.x[i] - s.x[j], s.y[i] - s.y[j], s.z[i] - s.z[j],
                                       s.scale * (s.radius[i] + s.radius[j]), pair_weight(s.radius[i], s.radius[j], inv_rc3));
      c += q.delta > 0.0;
    }
  return c;
}

// Steps of a growth at the overlap bound, as the protocol's growth stage drives it:
// φ ← φ(1 + 3·10^-4·clamp(1 − δ/δ*, −1, 1)), δ* = 10^-2 (milliseconds per step, list
// builds); then each kernel alone on the state it reached (time_kernels).
struct GrowthTimes {
  double step_ms = 0, step_cpu_ms = 0, build_ms = 0;  // wall; CPU / threads
  long builds = 0, updates = 0;  // full list builds (the first after the reorder included), partial updates
  std::size_t pairs = 0, contacts = 0;
  std::size_t reduced = 0;  // spheres of the buffers' blocks the reduction reads (ForceField::reduced_spheres)
  KernelTimes kernels;
};

GrowthTimes time_growth(SphereState s, int threads, long steps, double movers, int repeat) {
  double volume = 0;
  for (double r : s.radius) volume += 4.0 / 3.0 * std::numbers::pi * r * r * r;
  Engine e(std::move(s), threads, DevicePlan{});
  e.set_list_mover_share(movers);
  e.reorder();
  double phi = volume * std::pow(e.state().scale, 3);
  FireMinimiser fire(e);
  const auto control = [&](const ForceSums& sums, long) {
    phi *= 1.0 + 3e-4 * std::clamp(1.0 - sums.max_overlap / 1e-2, -1.0, 1.0);
    e.state().scale = std::cbrt(phi / volume);
    return true;
  };
  const long builds0 = e.list().builds(), updates0 = e.list().updates();
  const auto t0 = Clock::now();
  const auto c0 = std::clock();
  const RelaxResult r = fire.drive(steps, control, [](const ForceSums&, long) {});
  GrowthTimes g;
  const double done = static_cast<double>(std::max<long>(r.steps, 1));
  g.step_ms = 1e3 * seconds_since(t0) / done;
  g.step_cpu_ms = 1e3 * cpu_since(c0) / done / threads;
  g.builds = e.list().builds() - builds0;
  g.updates = e.list().updates() - updates0;
  // One more build of the list on the state reached, timed (as the engine does it).
  std::vector<GridLevel> levels = e.levels();
  NeighbourList list(e.list().skin_factor());
  const auto b0 = std::clock();
  list.build(e.state(), levels, threads);
  g.build_ms = 1e3 * cpu_since(b0) / threads;
  g.pairs = list.pairs();
  g.contacts = contacts(e.state(), list);
  g.reduced = ForceField::reduced_spheres(list, e.state().size(), threads);
  g.kernels = time_kernels(e.state(), levels, list, threads, repeat);
  return g;
}

// Bytes each kernel must read and write at least (arrays × n × 8 B; the list's entries), MB.
struct StepBytes {
  double zero, pairs, reduce, power, move;
  double force() const { return zero + pairs + reduce; }
  double step() const { return force() + power + move; }
};

StepBytes step_bytes(std::size_t n, std::size_t pairs, std::size_t reduced) {
  const double N = static_cast<double>(n) * 1e-6, P = static_cast<double>(pairs) * 1e-6;
  const double R = static_cast<double>(reduced) * 1e-6;
  StepBytes b;
  b.zero = 4 * 8 * N;                      // fx, fy, fz, km written
  b.pairs = 8 * N + 4 * P + 4 * 8 * N      // offsets, neighbours, x, y, z, radius read
            + 2 * 4 * 8 * N;               // the four sums read and written once per sphere
  b.reduce = 4 * 4 * 8 * R;                // the buffers' reached blocks and the output read, both written
  b.power = 7 * 8 * N;                     // f, km, v read
  b.move = (4 + 6) * 8 * N + 3 * 4 * N     // f, km, x, v, reference positions read
           + 6 * 8 * N;                    // x, v written
  return b;
}

void print_breakdown(const Options& o, const SphereState& s) {
  const GrowthTimes g = time_growth(s, o.threads, o.breakdown, o.movers, o.repeat);
  const KernelTimes& k = g.kernels;
  const StepBytes b = step_bytes(s.size(), g.pairs, g.reduced);
  const double calls = static_cast<double>(std::max<long>(k.force.calls, 1));
  const double build_per_step = g.build_ms * static_cast<double>(g.builds) / static_cast<double>(o.breakdown);
  const double parts_ms = k.force_ms + k.power_ms + k.move_ms;
  std::printf("{\"breakdown\":{\"n\":%zu,\"threads\":%d,\"pairs_per_sphere\":%.2f,\"contact_share\":%.3f,"
              "\"pairs_per_second_per_core\":%.3e,\"force_ms\":%.3f,\"zero_ms\":%.3f,\"pairs_ms\":%.3f,"
              "\"wait_ms\":%.3f,\"reduce_ms\":%.3f,\"power_ms\":%.3f,\"move_ms\":%.3f,\"kernels_ms\":%.3f,",
              s.size(), o.threads, static_cast<double>(g.pairs) / static_cast<double>(s.size()),
              static_cast<double>(g.contacts) / static_cast<double>(std::max<std::size_t>(g.pairs, 1)),
              static_cast<double>(g.pairs) / (1e-3 * k.force_ms) / o.threads, k.force_ms, 1e3 * k.force.zero / calls,
              1e3 * k.force.pairs / calls, 1e3 * k.force.wait / calls, 1e3 * k.force.reduce / calls, k.power_ms,
              k.move_ms, parts_ms);
  std::printf("\"growth_step_cpu_ms\":%.3f,\"growth_step_ms\":%.3f,\"growth_steps\":%ld,\"movers\":%.2f,\"builds\":%ld,\"updates\":%ld,\"build_ms\":%.2f,\"build_ms_per_step\":%.3f,"
              "\"MB\":{\"zero\":%.1f,\"pairs\":%.1f,\"reduce\":%.1f,\"power\":%.1f,\"move\":%.1f,\"step\":%.1f},"
              "\"GBps\":{\"force\":%.2f,\"power\":%.2f,\"move\":%.2f,\"kernels\":%.2f,\"growth_step\":%.2f}}}\n",
              g.step_cpu_ms, g.step_ms, o.breakdown, o.movers, g.builds, g.updates, g.build_ms, build_per_step, b.zero, b.pairs, b.reduce, b.power,
              b.move, b.step(), b.force() / k.force_ms, b.power / k.power_ms, b.move / k.move_ms, b.step() / parts_ms,
              b.step() / g.step_cpu_ms);
  std::fflush(stdout);
  if (o.stream == 0) return;
  for (int t : {1, o.threads}) {
    const Bandwidth bw = stream_bandwidth(o.stream, t);
    std::printf("{\"stream\":{\"doubles\":%zu,\"threads\":%d,\"copy_GBps\":%.2f,\"triad_GBps\":%.2f}}\n", o.stream, t,
                bw.copy, bw.triad);
    if (o.threads == 1) break;
  }
}

Options parse(int argc, char** argv) {
  Options o;
  for (int a = 1; a + 1 < argc; a += 2) {
    const std::string k = argv[a], v = argv[a + 1];
    if (k == "--n") o.n = std::stoul(v);
    else if (k == "--threads") o.threads = std::stoi(v);
    else if (k == "--repeat") o.repeat = std::stoi(v);
    else if (k == "--ratio") o.ratio = std::stod(v);
    else if (k == "--target") o.target = std::stod(v);
    else if (k == "--phi0") o.phi0 = std::stod(v);
    else if (k == "--breakdown") o.breakdown = std::stol(v);
    else if (k == "--movers") o.movers = std::stod(v);
    else if (k == "--stream") o.stream = std::stoul(v);
    else if (k == "--latency") o.latency = std::stol(v);
    else {
      std::fprintf(stderr, "bench_kernels: unknown option %s\n", k.c_str());
      std::exit(2);
    }
  }
  return o;
}

}  // namespace

int main(int argc, char** argv) {
  const Options o = parse(argc, argv);
  double phi = 0;
  SphereState s = jammed_state(o, phi);
  // The breakdown's engine takes the spheres with their radii ascending, as the packing does:
  // kept before the spatial order below mixes each level's radii.
  SphereState by_radius;
  if (o.breakdown > 0) by_radius = s;
  std::vector<GridLevel> levels = make_levels(s.radius);
  NeighbourList list(0.2);
  // The engine's order (spatial_order): the packing returns the spheres in input order, whose
  // neighbours are anywhere in memory.
  spatial_order(s, levels, s.scale, list.skin_factor());
  const auto b0 = Clock::now();
  const int builds = 10;
  for (int b = 0; b < builds; ++b) list.build(s, levels, o.threads);
  const double build_s = seconds_since(b0) / builds;
  ForceField forces;
  forces.compute(s, list, o.threads);
  const auto t0 = Clock::now();
  double sink = 0;
  for (int r = 0; r < o.repeat; ++r) sink += forces.compute(s, list, o.threads).energy;
  const double secs = seconds_since(t0) / o.repeat;
  const double pairs = static_cast<double>(list.pairs());
  // The share of entries in contact: the evaluation scatters only those (forces.cpp).
  const double contact_share = static_cast<double>(contacts(s, list)) / std::max(pairs, 1.0);
  std::printf("{\"n\":%zu,\"threads\":%d,\"ratio\":%.0f,\"phi\":%.5f,\"pairs\":%.0f,\"pairs_per_sphere\":%.2f,\"contact_share\":%.3f,\"force_ms\":%.3f,"
              "\"pairs_per_second\":%.3e,\"pairs_per_second_per_core\":%.3e,\"build_ms\":%.2f,\"energy\":%.3e}\n",
              o.n, o.threads, o.ratio, phi, pairs, pairs / static_cast<double>(o.n), contact_share, 1e3 * secs, pairs / secs,
              pairs / secs / o.threads, 1e3 * build_s, sink / o.repeat);
  std::fflush(stdout);
  if (o.breakdown > 0) print_breakdown(o, by_radius);
  // On one processor each hand-over would wait for the scheduler: no figure of a cache line.
  if (o.latency > 0 && omp_get_num_procs() < 2) std::fprintf(stderr, "bench_kernels: --latency needs two processors\n");
  else if (o.latency > 0) std::printf("{\"latency\":{\"rounds\":%ld,\"one_way_ns\":%.1f}}\n", o.latency, handover_ns(o.latency));
}
