#pragma once
// The engine protocol's settings as JSON: one block for the resume fingerprint, `estimate
// --json`'s "packing" and `pack --json`'s "options" (docs/cli.md; docs/engine.md, "Protocol").
#include <nlohmann/json.hpp>

#include "kernels/packing.hpp"

namespace resos::io {

// Every field of PackingOptions that changes the packing of a given sample: what makes two
// packings of one sample the same. Not in it: seed and target_density (set per packing),
// threads, device and force_device_kernels (where it runs), progress (a callback).
nlohmann::json to_json(const kernels::PackingOptions& options);

}  // namespace resos::io
