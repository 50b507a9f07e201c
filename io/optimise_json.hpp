#pragma once
// The JSON of `resos optimise` (docs/outputs.md, "resos optimise"): the share space, the CPM
// surrogate's scan and optimum, every evaluation, the response surface and the optimum with its
// range. The command adds the mixture, its inputs and the times.
#include <nlohmann/json.hpp>

#include "optimise/search.hpp"
#include "optimise/share_space.hpp"
#include "resos/mixture.hpp"

namespace resos::io {

// points_limit: the surrogate's lattice is written when it has at most this many points.
nlohmann::json to_json(const optimise::SearchResult& result, const optimise::ShareSpace& space, const Mixture& mixture,
                       std::size_t points_limit = 20000);

}  // namespace resos::io
