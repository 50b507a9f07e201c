#pragma once
// JSON of `resos setup --json` and `resos estimate --json` (docs/cli.md, docs/outputs.md).
#include <nlohmann/json.hpp>

#include "resos/estimate.hpp"
#include "resos/setup.hpp"

namespace resos::io {

// The setup: mode, N, m, effective m, K/N, β, the limits, notes and one entry per fraction.
nlohmann::json to_json(const Setup& setup);

// Estimate: `estimate.mean`, `estimate.stderr` (null for R = 1), `fractions_effective`,
// `seconds`, and `fractions`: one entry per (repetition, fraction), in repetition then size
// order, with `repetition`, `fraction`, `d_min`, `d_max`, `p`, `active`, `boundary`,
// `v_active`, `v_boundary`, `container_volume`, `local_density`, `branch`, `status`, `seconds`
// and what recomputes the estimate (`weight`, `threshold`, `container_plus`, `container`); plus
// `setup`, `repetitions`, `fraction_summary`, the packing protocol, inputs, seed and the
// resume fingerprint of the inputs.
nlohmann::json to_json(const EstimateResult& result);

}  // namespace resos::io
