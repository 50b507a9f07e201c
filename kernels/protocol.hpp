#pragma once
// The jamming protocol of docs/engine.md, "Protocol", on an Engine: 1. quench, 2. overlap-
// controlled growth (GrowthController), 3. refinement and bisection, 4. release and the
// independent check. pack() (packing.cpp) runs the phases in that order.
#include <chrono>
#include <cstddef>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "kernels/engine.hpp"
#include "kernels/fire.hpp"
#include "kernels/packing.hpp"
#include "kernels/random.hpp"

namespace resos::kernels {

// A number in an engine message: six significant digits.
std::string format_number(double v);

// A sample's density in the unit box, φ = scale³·V (V = Σ 4/3 π r³), and the box's limit:
// the minimum image needs R_i + R_j < L/2 for the two largest spheres.
class SampleBox {
 public:
  SampleBox(const SphereState& sorted, double volume);  // radii ascending, V
  double scale_for(double phi) const { return std::cbrt(phi / volume_); }
  double phi_limit() const { return phi_limit_; }
  double d_max() const { return 2.0 * r_max_; }
  // The error for a density at which the largest pair no longer fits; says what would.
  SampleError too_large(double phi) const;

 private:
  std::size_t n_;
  double volume_, r_max_, r_second_, phi_limit_;
};

// Progress reports, a few a second at most, and always when forced.
class ProgressReporter {
 public:
  ProgressReporter(const PackingOptions& options, std::chrono::steady_clock::time_point t0) : o_(options), t0_(t0), last_(t0) {}
  void report(const char* stage, double phi, const ForceSums& sums, double upper, long steps, bool force);

 private:
  const PackingOptions& o_;
  std::chrono::steady_clock::time_point t0_, last_;
};

// Step 2: one continuous FIRE run in which φ grows by up to `compression_step` per step while
// the largest overlap stays below δ*, and shrinks when it is above. When growth stalls the run
// returns so that the contact network is judged between runs: kicked if it is not rigid, else
// the settle lowers δ* until the state is valid. At a target density growth is held.
class GrowthController {
 public:
  // δ* of the quench and of growth's start (annealed: the larger anneal_overlap).
  static double initial_overlap(const PackingOptions& o, bool anneal);
  GrowthController(const PackingOptions& o, bool anneal, const SampleBox& box, Engine& engine, double phi, long step);

  // After each force evaluation of the growth run, at total step `at`: false ends the run.
  bool control(const ForceSums& sums, long at);
  // Between runs: a stalled growth's contact network judged, and kicked if not rigid.
  void after_run(SplitMix& rng);

  bool finished() const { return finished_; }
  bool reached_target() const { return reached_target_; }
  double phi() const { return phi_; }
  const char* stage() const { return phase_ == Phase::grow ? "compress" : phase_ == Phase::settle ? "settle" : "hold"; }

 private:
  enum class Phase { grow, settle, hold };
  // Growth window check: false when the run must return for a network check.
  bool check_stall(long at);
  // The next density from the largest overlap against δ*.
  double next_density(const ForceSums& sums, long at);

  const PackingOptions& o_;
  const SampleBox& box_;
  Engine& engine_;
  const bool anneal_;
  const double tol_, rate_;
  static constexpr long window_ = 200;  // steps between stall checks
  Phase phase_ = Phase::grow;
  double phi_, delta_star_;
  long check_step_, hold_step_ = 0, overlap_step_;
  double check_phi_, overlap_then_ = 1e300;
  bool falling_ = true;         // the largest overlap still falls: hold φ rather than shrink
  bool finished_ = false, reached_target_ = false;
  bool check_network_ = false;  // growth stalled: judge the contact network after the run
  int kicks_ = 0;
};

// One packing in progress: the engine, the minimiser and the protocol's bookkeeping.
class JammingProtocol {
 public:
  JammingProtocol(std::span<const double> diameters, const PackingOptions& options);
  void quench();
  void grow();
  void refine();
  // The densest valid state in the caller's order and unit; the engine is released.
  Packing release();

 private:
  // One refinement trial at φ: relaxed to the tolerance, kicked while held by unstable chains.
  RelaxResult trial(long budget);
  void keep_valid_state();
  auto ticker(const char* stage) {
    return [this, stage](const ForceSums& sums, long k) { progress_.report(stage, phi_, sums, phi_jammed_, steps_ + k, false); };
  }

  const PackingOptions& o_;
  std::chrono::steady_clock::time_point t0_;
  DevicePlan plan_;
  int threads_;
  std::optional<SampleBox> box_;
  std::optional<Engine> engine_;
  std::optional<FireMinimiser> fire_;
  ProgressReporter progress_;
  SplitMix rng_;
  bool anneal_ = false, reached_target_ = false;
  double polydispersity_ = 0;
  double phi_ = 0, phi_valid_ = 0, phi_jammed_ = 0;
  double peak_ = 0;  // the largest φ set so far (Packing::peak_density)
  long steps_ = 0;
  std::vector<double> best_x_, best_y_, best_z_;
};

}  // namespace resos::kernels
