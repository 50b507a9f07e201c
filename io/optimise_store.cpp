#include "io/optimise_store.hpp"

#include <cmath>
#include <stdexcept>

#include "io/json_file.hpp"
#include "io/resume_store.hpp"

namespace resos::io {
namespace {

using json = nlohmann::json;

json number_or_null(double x) { return std::isfinite(x) ? json(x) : json(nullptr); }

}  // namespace

json to_json(const optimise::Evaluation& e) {
  return {{"shares", e.shares},     {"density", e.density}, {"standard_error", number_or_null(e.standard_error)},
          {"cpm", number_or_null(e.cpm)}, {"seconds", e.seconds}, {"resumed", e.resumed},
          {"key", e.key},           {"stage", e.stage}};
}

OptimiseStore::OptimiseStore(std::filesystem::path dir) : dir_(std::move(dir)) {
  std::error_code ec;
  std::filesystem::create_directories(dir_ / "evaluations", ec);
  if (ec) throw std::runtime_error("--resume " + dir_.string() + ": cannot create the folder: " + ec.message());
}

std::optional<optimise::Evaluation> OptimiseStore::load(const std::string& key) const {
  const std::filesystem::path path = record(key);
  if (!std::filesystem::exists(path)) return std::nullopt;
  try {
    const json r = read_json_file(path);
    if (r.at("key").get<std::string>() != key) throw std::runtime_error("it holds the evaluation " + r.at("key").get<std::string>());
    optimise::Evaluation e;
    e.key = key;
    e.shares = r.at("shares").get<std::vector<double>>();
    e.density = r.at("density").get<double>();
    e.standard_error = r.at("standard_error").is_null() ? optimise::no_value : r.at("standard_error").get<double>();
    e.seconds = r.at("seconds").get<double>();
    return e;
  } catch (const std::exception& err) {
    throw std::runtime_error(path.string() + ": not a valid evaluation record (" + err.what() + "); remove it to redo that candidate");
  }
}

void OptimiseStore::save(const optimise::Evaluation& evaluation) const { write_json_atomically(record(evaluation.key), to_json(evaluation)); }

int OptimiseStore::count() const {
  int n = 0;
  std::error_code ec;
  for (const auto& f : std::filesystem::directory_iterator(dir_ / "evaluations", ec))
    if (f.path().extension() == ".json") ++n;
  return n;
}

int OptimiseStore::packing_count() const {
  int n = 0;
  std::error_code ec;
  for (const auto& d : std::filesystem::directory_iterator(dir_ / "packings", ec))
    if (d.is_directory()) n += resume_record_count(d.path());
  return n;
}

}  // namespace resos::io
