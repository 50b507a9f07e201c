// Engine benchmark on synthetic samples: monodisperse, log-normal radii, power-law PSDs.
//   bench_engine --n 10000 --dist mono --seed 1 [--threads T] [--overlap TOL] [--dphi TOL] [--step S]
//                [--anneal auto|on|off] [--anneal-overlap D] [--anneal-decay F] [--anneal-floor D]
//                [--warm on|off] (refinement trials below a jammed one from its state)
//                [--movers SHARE] (partial list updates, PackingOptions::list_mover_share) ...
//   dist: mono | lognormal:DELTA (relative std of radii) | power:RATIO (number density ∝ d^-3.5
//   between d_max/RATIO and d_max, the volume of a sieve curve with q = 0.5) | uniform:RATIO |
//   numpow:RATIO:EXP (number density ∝ d^-EXP; EXP = 1 log-uniform) |
//   classes:d1/v1,d2/v2,... (discrete sizes with volume shares, e.g. a glass-bead mixture) |
//   file:PATH (diameters, whitespace-separated, e.g. a fraction's sample from a snapshot; --n is ignored)
// Prints one JSON line per run.
#include <omp.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <random>
#include <algorithm>
#include <string>
#include <vector>

#include "kernels/packing.hpp"
#include "kernels/forces.hpp"

namespace {

std::vector<double> make_sample(const std::string& dist, std::size_t n, std::uint64_t seed) {
  std::vector<double> d(n, 1.0);
  std::mt19937_64 rng(seed ^ 0xabcdefULL);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  if (dist == "mono") return d;
  if (dist.rfind("file:", 0) == 0) {
    std::ifstream in(dist.substr(5));
    if (!in) {
      std::fprintf(stderr, "cannot read %s\n", dist.substr(5).c_str());
      std::exit(2);
    }
    d.clear();
    for (double x; in >> x;) d.push_back(x);
    return d;
  }
  const auto colon = dist.find(':');
  const std::string kind = dist.substr(0, colon);
  const double value = colon == std::string::npos ? 0.0 : std::stod(dist.substr(colon + 1));
  if (kind == "lognormal") {
    const double s = std::sqrt(std::log(1.0 + value * value));
    std::normal_distribution<double> g(0.0, s);
    for (auto& x : d) x = std::exp(g(rng) - 0.5 * s * s);
  } else if (kind == "power") {
    // number density ∝ d^-3.5 on [1/ratio, 1]: inverse cdf of a Pareto law, stratified.
    const double a = 2.5, lo = 1.0 / value;
    for (std::size_t i = 0; i < n; ++i) {
      const double r = (static_cast<double>(i) + u(rng)) / static_cast<double>(n);
      d[i] = std::pow(std::pow(lo, -a) - r * (std::pow(lo, -a) - 1.0), -1.0 / a);
    }
  } else if (kind == "numpow") {
    // numpow:RATIO:EXP — number density ∝ d^-EXP on [1/RATIO, 1], stratified (EXP = 1: log-uniform).
    const auto c2 = dist.find(':', colon + 1);
    const double e = c2 == std::string::npos ? 1.0 : std::stod(dist.substr(c2 + 1));
    const double lo = 1.0 / value;
    for (std::size_t i = 0; i < n; ++i) {
      const double r = (static_cast<double>(i) + u(rng)) / static_cast<double>(n);
      if (std::abs(e - 1.0) < 1e-12) d[i] = lo * std::pow(value, r);
      else {
        const double a = 1.0 - e;  // cdf ∝ d^a
        d[i] = std::pow(std::pow(lo, a) + r * (1.0 - std::pow(lo, a)), 1.0 / a);
      }
    }
  } else if (kind == "bidisperse") {
    // bidisperse:RATIO:PHI_LARGE — spheres of d = 1 and d = RATIO, the large ones holding the
    // volume share PHI_LARGE (default 0.6).
    const auto c2 = dist.find(':', colon + 1);
    const double share = c2 == std::string::npos ? 0.6 : std::stod(dist.substr(c2 + 1));
    const double nl = share / (value * value * value) / (share / (value * value * value) + (1.0 - share));
    const std::size_t large = static_cast<std::size_t>(std::llround(nl * static_cast<double>(n)));
    for (std::size_t i = 0; i < large; ++i) d[i] = value;
  } else if (kind == "classes") {
    // classes:d1/v1,d2/v2,...: discrete sizes with volume shares v (a glass-bead mixture),
    // numbers ∝ v/d³ rounded so that they sum to n.
    std::vector<double> ds, w;
    std::string rest = dist.substr(colon + 1);
    for (std::size_t p = 0; p < rest.size();) {
      const auto q = rest.find(',', p), sl = rest.find('/', p);
      ds.push_back(std::stod(rest.substr(p, sl - p)));
      w.push_back(std::stod(rest.substr(sl + 1, q == std::string::npos ? std::string::npos : q - sl - 1)) / std::pow(ds.back(), 3));
      p = q == std::string::npos ? rest.size() : q + 1;
    }
    double wt = 0; for (double x : w) wt += x;
    std::size_t k = 0; double acc = 0;
    for (std::size_t c = 0; c < ds.size(); ++c) {
      acc += w[c] / wt;
      const std::size_t to = c + 1 == ds.size() ? n : static_cast<std::size_t>(std::llround(acc * static_cast<double>(n)));
      for (; k < to; ++k) d[k] = ds[c];
    }
  } else if (kind == "uniform") {
    for (auto& x : d) x = 1.0 / value + u(rng) * (1.0 - 1.0 / value);
  } else {
    std::fprintf(stderr, "unknown distribution %s\n", dist.c_str());
    std::exit(2);
  }
  return d;
}

}  // namespace

int main(int argc, char** argv) {
  std::size_t n = 10000;
  std::string dist = "mono";
  resos::kernels::PackingOptions opt;
  int repeat = 1;
  for (int a = 1; a + 1 < argc; a += 2) {
    const std::string k = argv[a], v = argv[a + 1];
    if (k == "--n") n = std::stoul(v);
    else if (k == "--dist") dist = v;
    else if (k == "--seed") opt.seed = std::stoull(v);
    else if (k == "--threads") opt.threads = std::stoi(v);
    else if (k == "--overlap") opt.max_relative_overlap = std::stod(v);
    else if (k == "--dphi") opt.density_tolerance = std::stod(v);
    else if (k == "--step") opt.compression_step = std::stod(v);
    else if (k == "--phi0") opt.initial_density = std::stod(v);
    else if (k == "--target") opt.target_density = std::stod(v);
    else if (k == "--refine") opt.refine_step = std::stod(v);
    else if (k == "--budget") opt.refine_budget = std::stol(v);
    else if (k == "--jam") opt.jam_ratio = std::stod(v);
    else if (k == "--delta") opt.compression_overlap = std::stod(v);
    else if (k == "--rate") opt.compression_step = std::stod(v);
    else if (k == "--quench") opt.quench_steps = std::stol(v);
    else if (k == "--anneal") opt.anneal = v == "on" ? resos::kernels::Anneal::on : v == "off" ? resos::kernels::Anneal::off : resos::kernels::Anneal::automatic;
    else if (k == "--law") opt.contact_law = v == "plain" ? resos::kernels::ContactLaw::plain : resos::kernels::ContactLaw::weighted;
    else if (k == "--anneal-overlap") opt.anneal_overlap = std::stod(v);
    else if (k == "--anneal-decay") opt.anneal_decay = std::stod(v);
    else if (k == "--anneal-floor") opt.anneal_floor = std::stod(v);
    else if (k == "--kicks") opt.max_kicks = std::stoi(v);
    else if (k == "--warm") opt.refine_warm_start = v != "off";
    else if (k == "--movers") opt.list_mover_share = std::stod(v);
    else if (k == "--device") opt.device = v == "gpu" ? resos::kernels::Device::gpu : v == "auto" ? resos::kernels::Device::automatic : resos::kernels::Device::cpu;
    else if (k == "--repeat") repeat = std::stoi(v);
    else { std::fprintf(stderr, "unknown option %s\n", k.c_str()); return 2; }
  }
  if (std::getenv("RESOS_TRACE"))
    opt.progress = [](const resos::kernels::PackingProgress& p) {
      std::fprintf(stderr, "%-10s phi=%.6f ov=%.3g up=%.6f steps=%ld t=%.2f\n", p.stage, p.packing_density,
                   p.max_relative_overlap, p.upper_bound, p.steps, p.seconds);
    };
  for (int r = 0; r < repeat; ++r) {
    const auto d = make_sample(dist, n, opt.seed);
    const auto p = resos::kernels::pack(d, opt);
    double dmin = 1e300, dmax = 0;
    for (double x : d) { dmin = std::min(dmin, x); dmax = std::max(dmax, x); }
    std::printf("{\"dist\":\"%s\",\"n\":%zu,\"seed\":%llu,\"threads\":%d,\"phi\":%.6f,\"upper\":%.6f,\"overlap\":%.3g,"
                "\"seconds\":%.3f,\"steps\":%ld,\"rebuilds\":%ld,\"updates\":%ld,\"levels\":%d,\"size_ratio\":%.1f,\"dmax_over_L\":%.4f,"
                "\"us_per_sphere_step\":%.4f,\"pairs_per_sphere\":%.2f,\"annealed\":%s,\"contact_law\":\"%s\"}\n",
                dist.c_str(), d.size(), static_cast<unsigned long long>(opt.seed), p.threads, p.packing_density, p.upper_bound,
                p.max_relative_overlap, p.seconds, p.steps, p.neighbour_rebuilds, p.neighbour_updates, p.grid_levels, dmax / dmin,
                dmax / p.box_length, 1e6 * p.seconds / (static_cast<double>(p.steps) * static_cast<double>(d.size())), p.pairs_per_sphere,
                p.annealed ? "true" : "false", resos::kernels::contact_law_name(opt.contact_law));
    if (std::getenv("RESOS_CONTACTS")) {
      const double L = p.box_length, tol = 1e-3;
      std::vector<int> z(n, 0);
      for (std::size_t i = 0; i < n; ++i)
        for (std::size_t j = i + 1; j < n; ++j) {
          double dx = p.x[i] - p.x[j], dy = p.y[i] - p.y[j], dz = p.z[i] - p.z[j];
          dx -= L * std::nearbyint(dx / L); dy -= L * std::nearbyint(dy / L); dz -= L * std::nearbyint(dz / L);
          const double sg = 0.5 * (d[i] + d[j]);
          if ((std::sqrt(dx * dx + dy * dy + dz * dz) - sg) / sg < tol) { ++z[i]; ++z[j]; }
        }
      std::vector<std::size_t> o(n);
      for (std::size_t i = 0; i < n; ++i) o[i] = i;
      std::sort(o.begin(), o.end(), [&](auto a, auto b) { return d[a] < d[b]; });
      double vt = 0; for (double x : d) vt += x * x * x;
      for (int b = 0; b < 10; ++b) {
        double zs = 0, rat = 0, v = 0; std::size_t c = 0;
        for (std::size_t k = b * n / 10; k < (b + 1) * n / 10; ++k) { zs += z[o[k]]; rat += z[o[k]] < 4; v += d[o[k]] * d[o[k]] * d[o[k]]; ++c; }
        std::fprintf(stderr, "decile %d d=%.3f..%.3f vol=%.3f Z=%.2f rattlers=%.2f\n", b, d[o[b * n / 10]], d[o[(b + 1) * n / 10 - 1]], v / vt, zs / c, rat / c);
      }
    }
    std::fflush(stdout);
    ++opt.seed;
  }
}
