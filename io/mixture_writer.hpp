#pragma once
// Writes a mixture as a mixture file (docs/mixture-format.md) that read_mixture_file reads back
// to the same values: numbers in their shortest exact form, every PSD inline. A sieve imported
// from a CSV table is written as its `sieve` table, so the file stands alone.
#include <filesystem>
#include <string>

#include "resos/mixture.hpp"

namespace resos::io {

// The TOML text; `comment` (may hold several lines) goes first, each line after "# ".
std::string mixture_toml(const Mixture& mixture, const std::string& comment = "");

// mixture_toml written atomically (io/atomic_file.hpp): nothing under `path` on error.
void write_mixture_file(const std::filesystem::path& path, const Mixture& mixture, const std::string& comment = "");

}  // namespace resos::io
