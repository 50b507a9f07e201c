#include "io/packing_json.hpp"

namespace resos::io {

// A new field of PackingOptions must be either in the protocol below or named as left out in
// the header, and in tests/test_packing_json.cpp's list.
static_assert(sizeof(kernels::PackingOptions) == 208,
              "PackingOptions changed: add the new field to io::to_json(PackingOptions) (io/packing_json.cpp) and to "
              "tests/test_packing_json.cpp, then update this size");

nlohmann::json to_json(const kernels::PackingOptions& k) {
  nlohmann::json j = {{"max_relative_overlap", k.max_relative_overlap},
          {"density_tolerance", k.density_tolerance},
          {"initial_density", k.initial_density},
          {"compression_step", k.compression_step},
          {"compression_overlap", k.compression_overlap},
          {"quench_steps", k.quench_steps},
          {"refine_step", k.refine_step},
          {"refine_budget", k.refine_budget},
          {"refine_warm_start", k.refine_warm_start},
          {"jam_ratio", k.jam_ratio},
          {"max_steps", k.max_steps},
          {"max_kicks", k.max_kicks},
          {"contact_law", kernels::contact_law_name(k.contact_law)},
          {"anneal", kernels::anneal_name(k.anneal)},
          {"anneal_polydispersity", k.anneal_polydispersity},
          {"anneal_overlap", k.anneal_overlap},
          {"anneal_decay", k.anneal_decay},
          {"anneal_floor", k.anneal_floor}};
  // Only when on: results (and resume fingerprints) made without it keep their keys.
  if (k.list_mover_share > 0) j["list_mover_share"] = k.list_mover_share;
  return j;
}

}  // namespace resos::io
