#pragma once
// The mixture file (docs/mixture-format.md): TOML with [[component]] tables, each
// with a PSD given as discrete diameters, a sieve curve, a laser-granulometry CSV table or an
// analytic law. Every bad input is an InputError naming the file, the line and the key.
#include <filesystem>
#include <stdexcept>
#include <string>
#include <string_view>

#include "resos/mixture.hpp"

namespace resos::io {

// A bad input file. what() is one line: "FILE:LINE: KEY: what is wrong" (without ":LINE" when
// the line is unknown, e.g. a file that cannot be opened).
class InputError : public std::runtime_error {
 public:
  InputError(std::string file, int line, std::string key, const std::string& problem);

  const std::string& file() const { return file_; }
  int line() const { return line_; }       // 1-based; 0 if unknown
  const std::string& key() const { return key_; }  // e.g. "component[2].psd.shares"
  const std::string& problem() const { return problem_; }

 private:
  std::string file_;
  int line_;
  std::string key_;
  std::string problem_;
};

// Reads and validates a mixture file. Mixture::source is the path as given.
Mixture read_mixture_file(const std::filesystem::path& path);

// Parses mixture TOML text; `source_name` is the file name used in error messages, in
// Mixture::source, and as the base for relative CSV paths (its parent folder; the current
// folder if it has none). The returned mixture is known to discretise (size_classes succeeds).
Mixture parse_mixture(std::string_view toml_text, const std::string& source_name);

// Reads a laser-granulometry / sieve table: two columns, size (in the mixture's unit) and
// cumulative % passing; an optional header line, '#' comments, separated by commas, tabs or
// whitespace, or by semicolons (then a decimal comma is accepted). Sizes may be listed
// descending. The result is a sieve PsdSpec (basis mass, csv_file set); errors name the CSV
// file and its line.
PsdSpec read_psd_csv(const std::filesystem::path& csv_file);

}  // namespace resos::io
