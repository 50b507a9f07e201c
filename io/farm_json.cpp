#include "io/farm_json.hpp"

namespace resos::io {

using json = nlohmann::json;

json to_json(const FarmJob& job) {
  return {{"id", job.id}, {"repetition", job.repetition}, {"position", job.position}, {"target_density", job.target_density}, {"ahead", job.ahead}};
}

FarmJob farm_job_from_json(const json& j) {
  return {j.at("id").get<std::uint64_t>(), j.at("repetition").get<int>(), j.at("position").get<int>(), j.at("target_density").get<double>(),
          j.at("ahead").get<bool>()};
}

json to_json(const FarmPacking& p) {
  const FractionOutcome& o = p.outcome;
  return {{"job", to_json(p.job)},
          {"abandoned", p.abandoned},
          {"error", p.error},
          {"peak_density", p.peak_density},
          {"fraction", o.fraction},
          {"status", to_string(o.status)},
          {"container_volume", o.container_volume},
          {"box_length", o.box_length},
          {"packing_density", o.packing_density},
          {"max_relative_overlap", o.max_relative_overlap},
          {"seconds", o.seconds},
          {"steps", o.steps},
          {"annealed", o.annealed},
          {"device", o.device},
          {"warnings", o.warnings}};
}

FarmPacking farm_packing_from_json(const json& j) {
  FarmPacking p;
  p.job = farm_job_from_json(j.at("job"));
  p.abandoned = j.at("abandoned").get<bool>();
  p.error = j.at("error").get<std::string>();
  p.peak_density = j.at("peak_density").get<double>();
  FractionOutcome& o = p.outcome;
  o.repetition = p.job.repetition;
  o.fraction = j.at("fraction").get<int>();
  o.status = j.at("status").get<std::string>() == "aborted" ? FractionStatus::aborted : FractionStatus::packed;
  o.container_volume = j.at("container_volume").get<double>();
  o.box_length = j.at("box_length").get<double>();
  o.packing_density = j.at("packing_density").get<double>();
  o.max_relative_overlap = j.at("max_relative_overlap").get<double>();
  o.seconds = j.at("seconds").get<double>();
  o.steps = j.at("steps").get<long>();
  o.annealed = j.at("annealed").get<bool>();
  o.device = j.at("device").get<std::string>();
  o.warnings = j.at("warnings").get<std::vector<std::string>>();
  return p;
}

json to_json(const FarmStats& s) {
  return {{"ranks", s.ranks},
          {"packings", s.jobs},
          {"ahead", s.ahead},
          {"ahead_used", s.ahead_used},
          {"redone", s.redone},
          {"seconds_ahead_used", s.seconds_ahead_used},
          {"seconds_lost", s.seconds_lost}};
}

}  // namespace resos::io
