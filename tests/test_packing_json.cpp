// The engine protocol's JSON (io/packing_json): every field of PackingOptions that changes a
// packing is in it, so the resume fingerprint refuses a directory packed with other settings.
#include <doctest/doctest.h>

#include <functional>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "io/packing_json.hpp"
#include "io/resume_store.hpp"
#include "resos/setup.hpp"

using namespace resos;
using Change = std::pair<const char*, std::function<void(kernels::PackingOptions&)>>;

namespace {

// One change per field of PackingOptions away from its default. A field added to
// PackingOptions trips the static_assert in io/packing_json.cpp: add it here and to to_json.
const std::vector<Change> protocol_changes{
    {"max_relative_overlap", [](auto& k) { k.max_relative_overlap *= 2; }},
    {"density_tolerance", [](auto& k) { k.density_tolerance *= 2; }},
    {"initial_density", [](auto& k) { k.initial_density += 0.01; }},
    {"compression_step", [](auto& k) { k.compression_step *= 2; }},
    {"compression_overlap", [](auto& k) { k.compression_overlap *= 2; }},
    {"quench_steps", [](auto& k) { k.quench_steps += 1; }},
    {"refine_step", [](auto& k) { k.refine_step *= 2; }},
    {"refine_budget", [](auto& k) { k.refine_budget += 1; }},
    {"refine_warm_start", [](auto& k) { k.refine_warm_start = !k.refine_warm_start; }},
    {"contact_law", [](auto& k) { k.contact_law = kernels::ContactLaw::plain; }},
    {"anneal", [](auto& k) { k.anneal = kernels::Anneal::on; }},
    {"anneal_polydispersity", [](auto& k) { k.anneal_polydispersity *= 2; }},
    {"anneal_overlap", [](auto& k) { k.anneal_overlap *= 2; }},
    {"anneal_decay", [](auto& k) { k.anneal_decay = 0.999; }},
    {"anneal_floor", [](auto& k) { k.anneal_floor *= 2; }},
    {"max_kicks", [](auto& k) { k.max_kicks += 1; }},
    {"jam_ratio", [](auto& k) { k.jam_ratio *= 2; }},
    {"max_steps", [](auto& k) { k.max_steps += 1; }},
    {"list_mover_share", [](auto& k) { k.list_mover_share = 0.5; }},
};
// Set per packing (seed, target) or where it runs (threads, device, host kernels, progress):
// the same sample packs the same whatever they are, so a resume directory may mix them.
const std::vector<Change> placement_changes{
    {"seed", [](auto& k) { k.seed += 1; }},
    {"threads", [](auto& k) { k.threads = 3; }},
    {"target_density", [](auto& k) { k.target_density = 0.5; }},
    {"device", [](auto& k) { k.device = kernels::Device::automatic; }},
    {"force_device_kernels", [](auto& k) { k.force_device_kernels = true; }},
    {"progress", [](auto& k) { k.progress = [](const kernels::PackingProgress&) {}; }},
};

std::string fingerprint_with(const kernels::PackingOptions& packing) {
  const NumberDistribution psd = make_number_distribution({1.0, 2.0}, {3.0, 1.0});
  SetupOptions so;
  so.n = 200;
  EstimateOptions o;
  o.packing = packing;
  return io::fingerprint(io::resume_inputs(psd, make_setup(psd, so), o));
}

}  // namespace

TEST_CASE("packing_json: every protocol field of PackingOptions is in the JSON and changes the resume fingerprint") {
  const kernels::PackingOptions defaults;
  const nlohmann::json base = io::to_json(defaults);
  const std::string base_fingerprint = fingerprint_with(defaults);
  CHECK(base.size() == protocol_changes.size());  // one key per protocol field, no more
  for (const auto& [name, change] : protocol_changes) {
    CAPTURE(name);
    CHECK(base.contains(name));
    kernels::PackingOptions k = defaults;
    change(k);
    const nlohmann::json changed = io::to_json(k);
    CHECK(changed != base);
    REQUIRE(changed.contains(name));
    CHECK(changed.at(name) != base.at(name));
    CHECK(fingerprint_with(k) != base_fingerprint);
  }
  // Partial list updates off: the key is left out, as results made before they existed wrote it.
  kernels::PackingOptions full_builds = defaults;
  full_builds.list_mover_share = 0.0;
  CHECK_FALSE(io::to_json(full_builds).contains("list_mover_share"));
  CHECK(fingerprint_with(full_builds) != base_fingerprint);
  for (const auto& [name, change] : placement_changes) {
    CAPTURE(name);
    kernels::PackingOptions k = defaults;
    change(k);
    CHECK(io::to_json(k) == base);
    CHECK(fingerprint_with(k) == base_fingerprint);
  }
  // Every field is one of the two lists (19 + 6 = the fields of PackingOptions today).
  CHECK(protocol_changes.size() + placement_changes.size() == 25);
}
