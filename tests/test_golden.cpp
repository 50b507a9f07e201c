// Behaviour kept through refactoring: fixed seeds give the packings and the estimate recorded,
// to the last bit: the four packings re-recorded for the warm-started refinement (issue 15),
// the mixed ones and the estimate again when pairs of levels began to be searched from the
// larger side (the forces' summation order changed; docs/experiments.md, 2026-12-18), and all
// of them when partial list updates were turned on (the rows' order changed; 2026-12-21). The bits
// depend on the build: whether the compiler contracts a·b + c into FMA instructions and how wide
// it vectorises (omp simd reductions), so there are two sets: native Release builds on an FMA
// machine, and portable Release builds (RESOS_NATIVE=OFF; scripts/test.sh runs one). The
// sanitizer build's bits are different again and its runs slow, so it skips these cases. A
// deliberate change of the engine's results re-records them and says so in the commit.
#include <doctest/doctest.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "io/json_file.hpp"
#include "io/mixture_file.hpp"
#include "kernels/packing.hpp"
#include "resos/fraction_sample.hpp"
#include "resos/mixture.hpp"
#include "resos/setup.hpp"
#include "test_support.hpp"

namespace fs = std::filesystem;
using namespace resos;

namespace {

#if defined(__FMA__)
constexpr bool fma_build = true;
#else
constexpr bool fma_build = false;
#endif
using resos_test::sanitize_build;

// 64-bit FNV-1a over the bytes of the centres, x then y then z.
std::uint64_t position_hash(const kernels::Packing& p) {
  std::uint64_t h = 1469598103934665603ULL;
  for (const auto* a : {&p.x, &p.y, &p.z})
    for (double v : *a) {
      unsigned char b[sizeof v];
      std::memcpy(b, &v, sizeof v);
      for (unsigned char c : b) h = (h ^ c) * 1099511628211ULL;
    }
  return h;
}

struct Golden {
  double packing_density;
  long steps;
  std::uint64_t hash;
};

void check_golden(const kernels::Packing& p, const Golden& fma, const Golden& plain) {
  const Golden& g = fma_build ? fma : plain;
  char line[160];
  std::snprintf(line, sizeof line, "{%a, %ld, 0x%016llxULL}", p.packing_density, p.steps,
                static_cast<unsigned long long>(position_hash(p)));
  CAPTURE(line);  // the values to paste when re-recording
  CHECK(p.packing_density == g.packing_density);
  CHECK(p.steps == g.steps);
  CHECK(position_hash(p) == g.hash);
}

kernels::PackingOptions standard(std::uint64_t seed) {
  kernels::PackingOptions o;
  o.seed = seed;
  o.threads = 1;
  kernels::apply_accuracy(o, kernels::Accuracy::standard);
  return o;
}

// Radii with relative standard deviation `delta` (log-normal, mean 1).
std::vector<double> lognormal(std::size_t n, double delta, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  const double s = std::sqrt(std::log(1.0 + delta * delta));
  std::normal_distribution<double> g(0.0, s);
  std::vector<double> d(n);
  for (auto& x : d) x = std::exp(g(rng) - 0.5 * s * s);
  return d;
}

// Log-uniform diameters on [1/ratio, 1] (number density ∝ 1/d), stratified.
std::vector<double> log_uniform(std::size_t n, double ratio, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<double> d(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double r = (static_cast<double>(i) + u(rng)) / static_cast<double>(n);
    d[i] = std::pow(ratio, r) / ratio;
  }
  return d;
}

}  // namespace

TEST_CASE("golden: monodisperse 10^4, standard preset, seed 1" * doctest::skip(sanitize_build)) {
  const auto p = kernels::pack(std::vector<double>(10000, 1.0), standard(1));
  check_golden(p, {0x1.48b015529c742p-1, 3778, 0x309d5f8d80976663ULL}, {0x1.48c5ed344d11cp-1, 3488, 0x831625fe17fc1188ULL});
}

TEST_CASE("golden: log-normal 0.3 10^4, standard preset, seed 2" * doctest::skip(sanitize_build)) {
  const auto p = kernels::pack(lognormal(10000, 0.3, 7), standard(2));
  check_golden(p, {0x1.545b5fa96857p-1, 3216, 0x44c5490223056558ULL}, {0x1.5466307c3501bp-1, 2784, 0x3c175015d2083cf7ULL});
}

TEST_CASE("golden: size ratio 1000 (log-uniform) 2·10^4, standard preset, seed 3" * doctest::skip(sanitize_build)) {
  const auto p = kernels::pack(log_uniform(20000, 1000.0, 9), standard(3));
  check_golden(p, {0x1.59ee52f8670dcp-1, 3182, 0x8b8f4c8465a6b2a9ULL}, {0x1.598c79a4383fcp-1, 3248, 0xc5e77981f8874dc6ULL});
}

TEST_CASE("golden: Fuller3's fraction-1 sample at N = 10^4 (6 fractions, K/N = 0.51), standard preset" * doctest::skip(sanitize_build)) {
  const Mixture mixture = io::read_mixture_file(fs::path(RESOS_SOURCE_DIR) / "examples/fuller3.toml");
  const NumberDistribution psd = number_distribution(mixture);
  SetupOptions o;
  o.n = 10000;
  o.fractions = 6;
  o.active_share = 0.51;
  const Setup setup = make_setup(psd, o);
  const FractionSetup& f1 = *setup.nonempty().front();
  const FractionSample sample = make_fraction_sample(psd, f1, o.n, sampling_offset(1, 0, f1.index));
  const auto p = kernels::pack(sample.diameter, standard(packing_seed(1, 0, f1.index)));
  check_golden(p, {0x1.7179e9290848dp-1, 4994, 0x1c32a06d322f2dc2ULL}, {0x1.70de3dadd6ccp-1, 5052, 0x747d717720291404ULL});
}

TEST_CASE("golden: estimate of the wide example at N = 5000 (CLI, fast preset, one thread)" * doctest::skip(sanitize_build)) {
  const resos_test::TempDir tmp("golden_wide");
  const fs::path& dir = tmp.path;
  const fs::path json = dir / "wide.json";
  const std::string cmd = std::string(RESOS_BINARY) + " estimate " + RESOS_SOURCE_DIR +
                          "/examples/concrete_wide.toml --n 5000 --seed 4 --threads 1 --accuracy fast --no-resume --quiet --json " +
                          json.string() + " > " + (dir / "out.txt").string() + " 2>&1";
  REQUIRE(std::system(cmd.c_str()) == 0);
  const nlohmann::json j = io::read_json_file(json);
  const double mean = j.at("estimate").at("mean").get<double>();
  std::uint64_t h = 1469598103934665603ULL;  // FNV-1a over every fraction's container volume
  for (const auto& f : j.at("fractions")) {
    const double c = f.at("container").get<double>();
    unsigned char b[sizeof c];
    std::memcpy(b, &c, sizeof c);
    for (unsigned char x : b) h = (h ^ x) * 1099511628211ULL;
  }
  char line[120];
  std::snprintf(line, sizeof line, "{%a, 0x%016llxULL}", mean, static_cast<unsigned long long>(h));
  CAPTURE(line);
  const double golden_mean = fma_build ? 0x1.e598062608c5fp-1 : 0x1.e6d059ea04ed6p-1;
  const std::uint64_t golden_hash = fma_build ? 0x6e1349b97079a6f8ULL : 0xb0b0bc8f7756d0f5ULL;
  CHECK(mean == golden_mean);
  CHECK(h == golden_hash);
}
