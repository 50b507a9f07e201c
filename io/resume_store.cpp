#include "io/resume_store.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <stdexcept>
#include <system_error>

#include "io/atomic_file.hpp"
#include "io/json_file.hpp"
#include "io/packing_json.hpp"

namespace resos::io {
namespace {

using json = nlohmann::json;
constexpr int resume_format = 2;  // 2: the weighted contact law (older records packed with the plain law)

json read_record(const std::filesystem::path& path) {
  try {
    return read_json_file(path);
  } catch (const std::runtime_error& e) {
    std::string why = e.what();
    if (why.starts_with(path.string() + ": ")) why.erase(0, path.string().size() + 2);  // named once
    throw std::runtime_error(path.string() + ": not a valid resume record (" + why + "); remove it to redo that packing");
  }
}

// The first key of `inputs` whose value `stored` lacks or holds otherwise.
std::string first_difference(const json& inputs, const json& stored) {
  for (auto it = inputs.begin(); it != inputs.end(); ++it)
    if (!stored.contains(it.key()) || stored.at(it.key()) != it.value()) return it.key();
  return "?";
}

json record_of(const FractionOutcome& o) {
  return {{"repetition", o.repetition},
          {"fraction", o.fraction},
          {"status", to_string(o.status)},
          {"active", o.active},
          {"v_active", o.v_active},
          {"v_boundary", o.v_boundary},
          {"target_density", o.target_density},
          {"container_volume", o.container_volume},
          {"box_length", o.box_length},
          {"packing_density", o.packing_density},
          {"max_relative_overlap", o.max_relative_overlap},
          {"packing_seed", o.packing_seed},
          {"seconds", o.seconds},
          {"steps", o.steps},
          {"annealed", o.annealed},
          {"device", o.device},
          {"warnings", o.warnings}};
}

FractionOutcome outcome_of(const json& r, int repetition, int fraction, const std::filesystem::path& where) {
  FractionOutcome o;
  o.repetition = repetition;
  o.fraction = fraction;
  const std::string status = r.at("status").get<std::string>();
  if (status != "packed" && status != "aborted") throw std::runtime_error("--resume: " + where.string() + ": unknown status '" + status + "'");
  o.status = status == "packed" ? FractionStatus::packed : FractionStatus::aborted;
  o.active = r.at("active").get<std::size_t>();
  o.v_active = r.at("v_active").get<double>();
  o.v_boundary = r.at("v_boundary").get<double>();
  o.target_density = r.at("target_density").get<double>();
  o.container_volume = r.at("container_volume").get<double>();
  o.box_length = r.at("box_length").get<double>();
  o.packing_density = r.at("packing_density").get<double>();
  o.max_relative_overlap = r.at("max_relative_overlap").get<double>();
  o.seconds = r.at("seconds").get<double>();
  o.steps = r.at("steps").get<long>();
  o.annealed = r.value("annealed", false);
  o.device = r.at("device").get<std::string>();
  o.warnings = r.at("warnings").get<std::vector<std::string>>();
  o.resumed = true;
  return o;
}

}  // namespace

json resume_inputs(const NumberDistribution& psd, const Setup& setup, const EstimateOptions& o) {
  json fractions = json::array();
  for (const auto& f : setup.fraction) {
    json window = {f.lower, f.upper, f.empty ? 0.0 : f.window_upper};
    if (!f.empty && f.n != setup.n) window.push_back(f.n);  // under a box target only: older inputs keep their fingerprint
    fractions.push_back(window);
  }
  return {{"format", resume_format},
          {"diameter", psd.diameter},
          {"probability", psd.probability},
          {"n", setup.n},
          {"no_boundary", setup.no_boundary},
          {"fractions", fractions},
          {"seed", o.seed},
          {"skip", o.skip},
          {"skip_bound", o.skip ? o.skip_bound : 0.0},
          {"packing", to_json(o.packing)}};
}

std::string fingerprint(const json& inputs) {
  std::uint64_t h = 0xcbf29ce484222325ull;  // FNV-1a 64
  for (unsigned char ch : inputs.dump()) h = (h ^ ch) * 0x100000001b3ull;
  char hex[17];
  std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(h));
  return hex;
}

std::filesystem::path resume_record_path(const std::filesystem::path& dir, int repetition, int fraction) {
  char name[64];
  std::snprintf(name, sizeof name, "rep%04d_fraction%04d.json", repetition, fraction);
  return dir / name;
}

int resume_record_count(const std::filesystem::path& dir) {
  int count = 0, repetition = 0, fraction = 0;
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator(dir, ec)) {
    // Exactly a record's name: not inputs.json, the lock, or a record's temporary file.
    const std::string name = entry.path().filename().string();
    count += std::sscanf(name.c_str(), "rep%d_fraction%d", &repetition, &fraction) == 2 &&
             name == resume_record_path({}, repetition, fraction).string();
  }
  return count;
}

ResumeStore::ResumeStore(std::filesystem::path dir, const json& inputs) : dir_(std::move(dir)), fingerprint_(fingerprint(inputs)) {
  std::error_code ec;
  std::filesystem::create_directories(dir_, ec);
  if (ec) throw std::runtime_error("--resume: cannot create " + dir_.string() + ": " + ec.message());
  const auto file = dir_ / "inputs.json";
  if (!std::filesystem::exists(file)) {
    write_text_atomically(file, inputs.dump(1) + "\n");
    return;
  }
  const json stored = read_record(file);
  if (stored != inputs)
    throw std::runtime_error("--resume: " + dir_.string() + " holds results of a different mixture or options (they differ in '" +
                             first_difference(inputs, stored) + "'); use another directory or remove it");
}

std::optional<FractionOutcome> ResumeStore::load(int repetition, int fraction) const {
  const auto path = resume_record_path(dir_, repetition, fraction);
  if (!std::filesystem::exists(path)) return std::nullopt;
  const json record = read_record(path);
  if (record.value("fingerprint", std::string{}) != fingerprint_)
    throw std::runtime_error("--resume: " + path.string() + " belongs to a different mixture or options; refusing to mix results");
  return outcome_of(record, repetition, fraction, path);
}

void ResumeStore::save(const FractionOutcome& outcome) const {
  json record = record_of(outcome);
  record["fingerprint"] = fingerprint_;
  write_text_atomically(resume_record_path(dir_, outcome.repetition, outcome.fraction), record.dump(1) + "\n");
}

std::string ResumeStore::where(int repetition, int fraction) const { return resume_record_path(dir_, repetition, fraction).string(); }

FileLock::FileLock(const std::filesystem::path& file) {
  fd_ = ::open(file.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd_ >= 0 && ::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
    ::close(fd_);
    fd_ = -1;
  }
}

FileLock::~FileLock() {
  if (fd_ >= 0) ::close(fd_);
}

}  // namespace resos::io
