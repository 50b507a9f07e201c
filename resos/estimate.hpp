#pragma once
// The RESOS estimate (DESIGN §5–§8): for each repetition, the non-empty fractions in increasing
// size are sampled, packed (or skipped / aborted, §7) and combined by the recursion.
//
// The engine is reached through a `Packer` (default: kernels::pack), so tests inject a fake
// one. A resume directory keeps each finished packing's result as a small JSON file written as
// it completes (with a fingerprint of the inputs); rerunning the same command redoes only the
// missing packings and gives the identical estimate. Snapshot writing and progress reporting
// are callbacks: the CLI wires them to io/ and the terminal.
#include <atomic>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "kernels/packing.hpp"
#include "resos/fraction_sample.hpp"
#include "resos/number_distribution.hpp"
#include "resos/recursion.hpp"
#include "resos/setup.hpp"

namespace resos {

inline constexpr double default_skip_bound = 0.4;  // b, lower bound on local densities (§7)

enum class FractionStatus {
  packed,   // jammed packing, C(z) measured
  aborted,  // compression stopped at C_i⁺ ≤ A_i (§7): C_{1..i} = A_i exactly
  skipped,  // A_i ≥ V_i/b: not packed (§7)
};
const char* to_string(FractionStatus status);

struct EstimateOptions {
  int repetitions = 1;                 // R
  std::uint64_t seed = 1;              // fixes every sample and packing
  bool skip = true;                    // skip and abort (§7); false: pack every fraction fully
  double skip_bound = default_skip_bound;
  kernels::PackingOptions packing;     // engine settings; seed, target_density, progress are set per packing
  std::filesystem::path resume_dir;    // empty: no resume
  // Repetitions packed side by side (§8), each packing with packing.threads threads (then > 0:
  // a worker thread has no OpenMP default to fall back on). The repetitions are independent, so
  // the estimate equals that of one job with the same packing.threads, bit for bit.
  int jobs = 1;
  // Raised from outside (the CLI's SIGINT/SIGTERM handler) to stop the run: estimate() throws
  // EstimateInterrupted at the next fraction or progress report of a packing. Null: never.
  const std::atomic<bool>* stop = nullptr;
};

// Thrown when EstimateOptions::stop was raised. The packings finished before are in the resume
// directory; the one in progress is lost.
struct EstimateInterrupted : std::runtime_error {
  using std::runtime_error::runtime_error;
};

using Packer = std::function<kernels::Packing(std::span<const double> diameters, const kernels::PackingOptions& options)>;
// kernels::pack
Packer default_packer();

// One fraction of one repetition.
struct FractionOutcome {
  int repetition = 0;                 // 0-based
  int fraction = 0;                   // FractionSetup::index (1-based, empty ones counted)
  FractionStatus status = FractionStatus::packed;
  Branch branch = Branch::controlling;
  std::size_t active = 0;             // L_i
  std::size_t boundary = 0;
  double p = 0;                       // p_i
  double weight = 0;                  // w_i = p_i / L_i
  double v_active = 0, v_boundary = 0;
  double volume = 0;                  // V_i = w_i·V_act
  double threshold = 0;               // A_i = C_{1..i−1} + V_i
  double target_density = 0;          // abort target given to the engine (0: none)
  double container_volume = 0;        // C(z) = L³ (NaN if skipped)
  double container_plus = 0;          // C_i⁺ = w_i·(C(z) − V_bnd) (NaN if skipped)
  double container = 0;               // C_{1..i}
  double local_density = 0;           // V_act/(C(z) − V_bnd) (NaN if skipped; a lower bound if aborted)
  double partial_estimate = 0;        // (V_1 + … + V_i)/C_{1..i}
  double packing_density = 0;         // of the returned state (NaN if skipped)
  double box_length = 0;              // L (NaN if skipped)
  double dmax_over_l = 0;             // largest sphere of the sample / L (NaN if skipped)
  double sample_d_min = 0, sample_d_max = 0;
  double max_relative_overlap = 0;    // from the engine's verification pass
  double offset = 0;                  // sampling offset u
  std::uint64_t packing_seed = 0;
  double seconds = 0;                 // packing time (as recorded when resumed)
  long steps = 0;
  bool annealed = false;              // the engine used its annealed settle (PackingOptions::anneal)
  bool resumed = false;               // read from the resume directory
  std::string device;
  std::vector<std::string> warnings;
};

struct RepetitionOutcome {
  int repetition = 0;
  double estimate = 0;                // Φ̂ = ΣV_i / C_{1..m}
  double seconds = 0;
  std::vector<FractionOutcome> fractions;  // non-empty fractions in increasing size
};

// One fraction over all repetitions: mean ± standard error.
struct FractionSummary {
  int fraction = 0;
  int packed = 0, aborted = 0, skipped = 0, controlling = 0;
  double local_density_mean = 0, local_density_stderr = 0;  // over fully packed repetitions (NaN if none / one)
  double partial_estimate_mean = 0, partial_estimate_stderr = 0;
  double seconds = 0;                 // packing time summed over repetitions
};

struct EstimateResult {
  Setup setup;
  EstimateOptions options;            // progress callback cleared
  std::vector<RepetitionOutcome> repetitions;
  std::vector<FractionSummary> fractions;
  double mean = 0;                    // mean Φ̂ over repetitions
  double standard_error = 0;          // its standard error s/√R (NaN for R = 1)
  int packed = 0, aborted = 0, skipped = 0, resumed = 0;
  double packing_seconds = 0;         // packing time of this run (resumed packings excluded)
  // Estimated time skip and abort saved: skipped × t̄ + Σ_aborted max(0, t̄ − t), t̄ the mean time
  // of the fully packed fractions (0 when none was packed fully).
  double seconds_saved = 0;
  double seconds = 0;                 // wall time of the whole estimate
  std::string fingerprint;            // of the inputs (resume)
  std::vector<std::string> notes;     // e.g. packed local densities below the skip bound b
};

enum class EstimateEventKind { fraction_started, fraction_finished, repetition_finished, packing_progress };

struct EstimateEvent {
  EstimateEventKind kind;
  int repetition = 0;                 // 0-based
  int position = 0;                   // 1-based among the non-empty fractions
  int count = 0;                      // non-empty fractions
  const FractionSetup* fraction = nullptr;
  const FractionOutcome* outcome = nullptr;        // fraction_finished
  const RepetitionOutcome* repetition_outcome = nullptr;  // repetition_finished
  const kernels::PackingProgress* progress = nullptr;     // packing_progress
  std::string note;                   // fraction_started: "skip", "pack", "abort at φ ≥ …", "resume"
};

// What a fresh packing hands to a snapshot writer.
struct FractionPacking {
  const FractionSetup& fraction;
  const FractionSample& sample;
  const kernels::Packing& packing;
  const FractionOutcome& outcome;
};

struct EstimateHooks {
  Packer packer;                                            // empty: default_packer()
  std::function<void(const FractionPacking&)> on_packing;   // after each fresh packing (snapshots)
  std::function<void(const EstimateEvent&)> on_event;       // progress / report
};

// Runs the estimate. Throws std::invalid_argument for bad options, std::runtime_error for a
// resume directory holding results of other inputs, and lets the packer's errors through
// (results finished before are already in the resume directory; with jobs > 1 the packings
// still running are stopped at their next progress report). With jobs > 1 the packer, the
// hooks and the events are called from several threads: events, snapshots and progress
// reports one at a time (under one lock), packers side by side.
EstimateResult estimate(const NumberDistribution& psd, const Setup& setup, const EstimateOptions& options, const EstimateHooks& hooks = {});

// The inputs a resume directory must match (distribution, setup, N, seed, skip, engine settings)
// and their fingerprint (64-bit FNV-1a of the canonical JSON, hex).
nlohmann::json resume_inputs(const NumberDistribution& psd, const Setup& setup, const EstimateOptions& options);
std::string fingerprint(const nlohmann::json& inputs);
// Where the result of (repetition, fraction) is kept in a resume directory.
std::filesystem::path resume_record_path(const std::filesystem::path& dir, int repetition, int fraction);
// Finished packings kept in a resume directory (records named as resume_record_path names them).
int resume_record_count(const std::filesystem::path& dir);

// JSON of DESIGN §11. Estimate: `estimate.mean`, `estimate.stderr` (null for R = 1),
// `fractions_effective`, `seconds`, and `fractions`: one entry per (repetition, fraction), in
// repetition then size order, with `repetition`, `fraction`, `d_min`, `d_max`, `p`, `active`,
// `boundary`, `v_active`, `v_boundary`, `container_volume`, `local_density`, `branch`, `status`,
// `seconds` and what recomputes the estimate (`weight`, `threshold`, `container_plus`,
// `container`); plus `setup`, `repetitions`, `fraction_summary`, inputs and seed.
nlohmann::json to_json(const Setup& setup);
nlohmann::json to_json(const EstimateResult& result);

}  // namespace resos
