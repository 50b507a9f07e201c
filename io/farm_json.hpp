#pragma once
// The MPI task farm's messages as JSON (docs/cluster.md): a job for a rank and the packing it
// hands back. Doubles round-trip exactly (nlohmann's shortest representation).
#include <nlohmann/json.hpp>

#include "resos/task_farm.hpp"

namespace resos::io {

nlohmann::json to_json(const FarmJob& job);
FarmJob farm_job_from_json(const nlohmann::json& j);
nlohmann::json to_json(const FarmPacking& p);
FarmPacking farm_packing_from_json(const nlohmann::json& j);
// The farm's facts in the estimate's JSON ("mpi", docs/outputs.md).
nlohmann::json to_json(const FarmStats& s);

}  // namespace resos::io
