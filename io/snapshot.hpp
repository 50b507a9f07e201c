#pragma once
// HDF5 snapshots of packings in the H5MD 1.1 layout, with an XDMF sidecar for ParaView.
//
// One file holds one packing (one frame):
//   /h5md                       version = {1,1}; author (name), creator (name = "resos", version)
//   /particles/trajectory/box   dimension = 3, boundary = {"periodic" x3}
//        edges/{step,time,value}   value [1][3] = {L, L, L}, unit
//   /particles/trajectory/position/{step,time,value}   value [1][N][3] (no unit: MDAnalysis)
//   /particles/trajectory/radius [N] double (unit), active [N] uint8, fraction [N] int32, id [N] int
//   /parameters/<name>          run metadata, one scalar dataset each (string or double)
// Strings are variable-length UTF-8.
// docs/outputs.md describes it and how to open it in ParaView, h5py and MDAnalysis.
#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <utility>
#include <vector>

namespace resos::io {

struct Snapshot {
  double box_length = 0.0;                     // periodic cube edge L
  std::span<const double> x, y, z;             // centres
  std::span<const double> diameter;            // stored as per-particle `radius` (= d/2)
  std::span<const std::uint8_t> active;        // optional (empty -> all 1): 1 active, 0 boundary sphere
  std::span<const std::int32_t> fraction;      // optional (empty -> all 0): fraction id per sphere
  std::string unit;                            // length unit, e.g. "mm" (`unit` of edges and radius); empty: none
  std::vector<std::pair<std::string, std::string>> text_parameters;  // run metadata
  std::vector<std::pair<std::string, double>> number_parameters;
};

// Writes `path` (.h5) and its sidecar xdmf_path(path), each under a temporary name renamed into
// place, so no truncated file is ever left under a final name. A text parameter named "author"
// becomes the H5MD author name (default: the login name).
// Throws std::invalid_argument (naming the path) for inconsistent or non-finite input: arrays of
// different lengths, no spheres, L <= 0, d <= 0, active not 0/1, bad parameter names.
// Throws std::runtime_error naming the path when a file cannot be created or written; then
// neither file exists under its final name. Calls are serialised (the HDF5 library is not
// thread-safe), so threads may call it concurrently for different paths.
void write_snapshot(const std::filesystem::path& path, const Snapshot& snapshot);

// Throws what write_snapshot would throw for the path alone, before anything is written:
// std::invalid_argument for a name the sidecar cannot reference (':', the extension .xdmf),
// std::runtime_error when `path` or its sidecar exists and is not a regular file.
void check_snapshot_path(const std::filesystem::path& path);

// The sidecar's name: `path` with its extension replaced by ".xdmf" (run.h5 -> run.xdmf).
std::filesystem::path xdmf_path(const std::filesystem::path& h5_path);

}  // namespace resos::io
