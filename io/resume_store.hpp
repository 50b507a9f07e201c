#pragma once
// The resume directory of an estimate (docs/outputs.md): inputs.json with the canonical inputs,
// one JSON record per finished packing (rep%04d_fraction%04d.json, with the inputs'
// fingerprint), and a lock file for the automatic directory of the CLI.
#include <filesystem>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "resos/estimate.hpp"

namespace resos::io {

// The inputs a resume directory must match (distribution, setup, N, seed, skip, engine
// settings) and their fingerprint (64-bit FNV-1a of the canonical JSON, hex).
nlohmann::json resume_inputs(const NumberDistribution& psd, const Setup& setup, const EstimateOptions& options);
std::string fingerprint(const nlohmann::json& inputs);
// Where the result of (repetition, fraction) is kept in a resume directory.
std::filesystem::path resume_record_path(const std::filesystem::path& dir, int repetition, int fraction);
// Finished packings kept in a resume directory (records named as resume_record_path names them).
int resume_record_count(const std::filesystem::path& dir);

// A resume directory as the estimate's ResultStore. The constructor creates the directory and
// writes inputs.json, or refuses (std::runtime_error) one that holds results of other inputs;
// load refuses a record of other inputs or an unreadable one, naming the file.
class ResumeStore final : public ResultStore {
 public:
  ResumeStore(std::filesystem::path dir, const nlohmann::json& inputs);
  ResumeStore(std::filesystem::path dir, const NumberDistribution& psd, const Setup& setup, const EstimateOptions& options)
      : ResumeStore(std::move(dir), resume_inputs(psd, setup, options)) {}

  std::optional<FractionOutcome> load(int repetition, int fraction) const override;
  void save(const FractionOutcome& outcome) const override;
  std::string where(int repetition, int fraction) const override;
  std::string location() const override { return dir_.string(); }

 private:
  std::filesystem::path dir_;
  std::string fingerprint_;
};

// An exclusive flock on a file for as long as the object lives (released by the kernel if the
// process dies): one run at a time in an automatic resume directory.
class FileLock {
 public:
  explicit FileLock(const std::filesystem::path& file);
  ~FileLock();
  FileLock(const FileLock&) = delete;
  FileLock& operator=(const FileLock&) = delete;
  bool held() const { return fd_ >= 0; }

 private:
  int fd_ = -1;
};

}  // namespace resos::io
