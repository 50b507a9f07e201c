#pragma once
// The resume directory of an optimisation (docs/optimise.md, "Resume"): one JSON record per
// finished evaluation, evaluations/KEY.json (KEY: the candidate estimate's fingerprint, so a
// record can only serve the same estimate), and packings/KEY/, the estimate's own resume
// directory (io::ResumeStore) while that candidate is being estimated.
#include <filesystem>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "optimise/candidate.hpp"

namespace resos::io {

class OptimiseStore final : public optimise::EvaluationStore {
 public:
  explicit OptimiseStore(std::filesystem::path dir);  // creates dir/evaluations
  // A record that cannot be read, or of another key, is a std::runtime_error naming the file.
  std::optional<optimise::Evaluation> load(const std::string& key) const override;
  void save(const optimise::Evaluation& evaluation) const override;  // atomically
  std::filesystem::path packings(const std::string& key) const override { return dir_ / "packings" / key; }
  const std::filesystem::path& dir() const { return dir_; }
  int count() const;          // records kept
  int packing_count() const;  // finished packings kept of candidates in flight

 private:
  std::filesystem::path record(const std::string& key) const { return dir_ / "evaluations" / (key + ".json"); }
  std::filesystem::path dir_;
};

nlohmann::json to_json(const optimise::Evaluation& e);

}  // namespace resos::io
