#pragma once
// JSON result files (docs/cli.md, docs/outputs.md): written atomically, read with errors that name the file.
#include <filesystem>

#include <nlohmann/json.hpp>

namespace resos::io {

// Writes `value` to `path` pretty-printed (2-space indent, trailing newline) under a temporary
// name renamed into place. JSON has no NaN or infinity and nlohmann would write them as null, so
// a non-finite number anywhere is refused: std::invalid_argument naming the file and the key
// (e.g. "fractions[2].local_density"); store such a value as null or a string on purpose.
// Invalid UTF-8 in a string, or a file that cannot be written: std::runtime_error naming the file.
// Nothing is left under `path` on error.
void write_json_atomically(const std::filesystem::path& path, const nlohmann::json& value);

// Parses the JSON file at `path`. Throws std::runtime_error naming the file: cannot be opened,
// or not valid JSON (with nlohmann's line and column).
nlohmann::json read_json_file(const std::filesystem::path& path);

}  // namespace resos::io
