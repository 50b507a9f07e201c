// Device selection (kernels/packing_device.hpp) and the device backend against the CPU one
// (forces_device.hpp, device_backend.hpp, cpu_backend.hpp). Without a GPU, and in any build, the device kernels'
// target regions run on the host (the initial device): that is how they are tested here.
#include <doctest/doctest.h>
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "kernels/engine.hpp"
#include "kernels/fire.hpp"
#include "kernels/forces.hpp"
#include "kernels/forces_device.hpp"
#include "kernels/neighbour_list.hpp"
#include "kernels/packing.hpp"
#include "kernels/packing_device.hpp"
#include "kernels/sphere_state.hpp"
#include "test_states.hpp"

using namespace resos::kernels;

namespace {

#ifdef RESOS_OFFLOAD
constexpr bool offload_build = true;
#else
constexpr bool offload_build = false;
#endif

bool gpu_visible() { return offload_build && omp_get_num_devices() > 0; }

bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

// Log-normal diameters (relative std 0.3, about 4 grid levels), fixed seed.
std::vector<double> lognormal_sample(std::size_t n, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  const double s = std::sqrt(std::log(1.09));
  std::normal_distribution<double> g(0.0, s);
  std::vector<double> d(n);
  for (auto& x : d) x = std::exp(g(rng));
  return d;
}

PackingOptions one_thread(std::uint64_t seed) {
  PackingOptions o;
  o.seed = seed;
  o.threads = 1;
  return o;
}

}  // namespace

TEST_CASE("offload: --device cpu runs the CPU kernels") {
  const DevicePlan plan = plan_device(Device::cpu, false);
  CHECK_FALSE(plan.device_kernels);
  CHECK(plan.label == "cpu");
  CHECK(plan.note.empty());
  CHECK(plan.initial_device);
  CHECK(plan.num_devices == omp_get_num_devices());
}

TEST_CASE("offload: --device auto without a GPU runs on the CPU and says why") {
  const DevicePlan plan = plan_device(Device::automatic, false);
  if (gpu_visible()) {
    CHECK(plan.device_kernels);
    CHECK(plan.label.rfind("gpu (device ", 0) == 0);
    CHECK_FALSE(plan.initial_device);
    return;
  }
  CHECK_FALSE(plan.device_kernels);
  CHECK(plan.label == "cpu");
  CHECK(contains(plan.note, "--device auto ran on the CPU"));
  CHECK(contains(plan.note, offload_build ? "omp_get_num_devices() = 0" : "RESOS_OFFLOAD=ON"));
  // The packing says so too.
  PackingOptions o = one_thread(3);
  o.device = Device::automatic;
  o.refine_step = 0;
  const std::vector<double> d(100, 1.0);
  const Packing p = pack(d, o);
  CHECK(p.device == "cpu");
  CHECK(p.device_note == plan.note);
  CHECK(p.ran_on_initial_device);
  CHECK(p.num_devices == omp_get_num_devices());
}

TEST_CASE("offload: --device gpu without a GPU is an error that names what is missing") {
  if (gpu_visible()) return;
  const std::string missing = offload_build ? "no GPU is visible to OpenMP" : "built without GPU offload";
  CHECK_THROWS_WITH_AS(plan_device(Device::gpu, false), doctest::Contains(missing.c_str()), std::invalid_argument);
  PackingOptions o = one_thread(1);
  o.device = Device::gpu;
  const std::vector<double> d(50, 1.0);
  CHECK_THROWS_WITH_AS(pack(d, o), doctest::Contains("--device gpu"), std::invalid_argument);
  // Forcing the device kernels does not turn a missing GPU into a success.
  o.force_device_kernels = true;
  CHECK_THROWS_AS(pack(d, o), std::invalid_argument);
}

TEST_CASE("offload: forced device kernels run on the initial device and say so") {
  const DevicePlan plan = plan_device(Device::cpu, true);
  CHECK(plan.device_kernels);
  CHECK(plan.initial_device);
  CHECK(plan.device_number == omp_get_initial_device());
  CHECK(target_runs_on_initial_device(plan.device_number));
  CHECK(contains(plan.label, "initial device"));
}

TEST_CASE("offload: device force kernel gives the CPU kernel's forces bit for bit at one thread") {
  const std::vector<double> d = lognormal_sample(600, 5);
  SphereState s;
  s.resize(d.size());
  std::vector<double> r(d.size());
  for (std::size_t i = 0; i < d.size(); ++i) r[i] = 0.5 * d[i];
  std::sort(r.begin(), r.end());
  std::mt19937_64 rng(17);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  double volume = 0;
  for (std::size_t i = 0; i < r.size(); ++i) {
    s.x[i] = u(rng); s.y[i] = u(rng); s.z[i] = u(rng);
    s.radius[i] = r[i];
    s.id[i] = static_cast<std::int32_t>(i);
    volume += 4.0 / 3.0 * M_PI * r[i] * r[i] * r[i];
  }
  s.scale = std::cbrt(0.66 / volume);  // dense: many overlaps
  s.contact_radius = *std::max_element(r.begin(), r.end());  // the engine's weighted law
  std::vector<GridLevel> levels = make_levels(s.radius);
  REQUIRE(levels.size() >= 3);
  NeighbourList list(0.2);
  list.build(s, levels, 1);
  ForceField cpu;
  const ForceSums a = cpu.compute(s, list, 1);
  REQUIRE(a.max_overlap > 0.01);

  const int dev = omp_get_initial_device();
  DeviceResidency resident(s, dev);
  DeviceForceField gpu(dev, s.size(), 1, false);
  gpu.upload_list(list);
  const ForceSums b = gpu.compute(s);
  CHECK(cpu.fx() == gpu.fx());  // bit for bit
  CHECK(cpu.fy() == gpu.fy());
  CHECK(cpu.fz() == gpu.fz());
  CHECK(cpu.stiffness() == gpu.stiffness());
  CHECK(b.max_overlap == a.max_overlap);  // a maximum does not depend on the order
  // Sums in another order: equal to rounding.
  CHECK(b.energy == doctest::Approx(a.energy).epsilon(1e-12));
  CHECK(b.pair_force2 == doctest::Approx(a.pair_force2).epsilon(1e-12));

  // Two CPU threads reduce their buffers in another association: the same forces to rounding.
  NeighbourList list2(0.2);
  list2.build(s, levels, 2);  // the same pairs, split for two threads
  ForceField cpu2;
  cpu2.compute(s, list2, 2);
  double worst = 0, scale = 0;
  const std::vector<double> fx2 = cpu2.fx(), fx_gpu = gpu.fx();
  for (std::size_t i = 0; i < s.size(); ++i) {
    worst = std::max(worst, std::abs(fx2[i] - fx_gpu[i]));
    scale = std::max(scale, std::abs(fx_gpu[i]));
  }
  CHECK(worst <= 1e-12 * scale);

  // A rebuilt list replaces the uploaded one (different pairs, same forces).
  gpu.release_list();
  list.build(s, levels, 1);
  gpu.upload_list(list);
  gpu.compute(s);
  cpu.compute(s, list, 1);
  CHECK(cpu.fx() == gpu.fx());
  CHECK(cpu.stiffness() == gpu.stiffness());
}

TEST_CASE("offload: device kernels on the host give the CPU packing bit for bit (N = 500, one thread)") {
  for (const bool poly : {false, true}) {
    CAPTURE(poly);
    const std::vector<double> d = poly ? lognormal_sample(500, 9) : std::vector<double>(500, 1.0);
    // The device path rebuilds its list in full at every trip: the CPU path compared with it
    // does the same (partial list updates off).
    PackingOptions cpu_options = one_thread(21);
    cpu_options.list_mover_share = 0.0;
    PackingOptions dev_options = cpu_options;
    dev_options.force_device_kernels = true;
    const Packing a = pack(d, cpu_options);
    const Packing b = pack(d, dev_options);
    CHECK(a.device == "cpu");
    CHECK(contains(b.device, "initial device"));
    CHECK(b.ran_on_initial_device);
    CHECK(b.num_devices == omp_get_num_devices());
    // Same trajectory: every force, FIRE sum and position in the same order of operations.
    CHECK(b.packing_density == a.packing_density);
    CHECK(std::abs(b.packing_density - a.packing_density) <= 1e-12);
    CHECK(b.upper_bound == a.upper_bound);
    CHECK(b.steps == a.steps);
    CHECK(b.neighbour_rebuilds == a.neighbour_rebuilds);
    CHECK(b.neighbour_updates == 0);
    CHECK(b.max_relative_overlap == a.max_relative_overlap);
    CHECK(b.max_relative_overlap <= 1e-4);
    CHECK(b.x == a.x);
    CHECK(b.y == a.y);
    CHECK(b.z == a.z);
    if (poly) CHECK(a.grid_levels >= 3);
  }
}

TEST_CASE("offload: FIRE on the device backend follows the CPU backend bit for bit (400 steps, one thread)") {
  const std::vector<double> d = lognormal_sample(800, 13);
  std::vector<double> r(d.size());
  for (std::size_t i = 0; i < d.size(); ++i) r[i] = 0.5 * d[i];
  SphereState start = resos_test::random_state_at(r, 0.62, 29);  // overlapping: many contacts, list rebuilds
  start.contact_radius = *std::max_element(r.begin(), r.end());
  Engine cpu(start, 1, plan_device(Device::cpu, false));
  Engine dev(start, 1, plan_device(Device::cpu, true));
  REQUIRE(cpu.levels().size() >= 3);
  FireMinimiser fire_cpu(cpu), fire_dev(dev);
  const RelaxResult a = fire_cpu.relax({1e-12, 400});
  const RelaxResult b = fire_dev.relax({1e-12, 400});
  CHECK(a.outcome == RelaxOutcome::step_limit);
  CHECK(b.outcome == a.outcome);
  CHECK(b.steps == a.steps);
  CHECK(b.sums.max_overlap == a.sums.max_overlap);
  CHECK(cpu.list().builds() > 1);
  CHECK(dev.list().builds() == cpu.list().builds());
  // Positions back on the host after the run, the same bits.
  CHECK(dev.state().x == cpu.state().x);
  CHECK(dev.state().y == cpu.state().y);
  CHECK(dev.state().z == cpu.state().z);
  CHECK(dev.state().x != start.x);  // it moved
}
