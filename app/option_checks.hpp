#pragma once
// Checks of option values where CLI11 parses them: whole numbers are read as signed and range
// checked (CLI11's own conversion wraps -5 into 2^64 − 5 for unsigned types, saturates 1e23 and
// reads 010 as octal), reals must be finite and in range, lists have no empty items. A bad value
// is a CLI::ValidationError "--OPTION: VALUE ...: give ..." (exit status 2); nothing is capped.
// The parse_* functions return the problem ("" if none) and are what the fuzz target drives.
#include <CLI/CLI.hpp>

#include <charconv>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <limits>
#include <sstream>
#include <string>
#include <system_error>
#include <vector>

#include "io/atomic_file.hpp"

namespace resos::app::checks {

__extension__ typedef __int128 wide_int;  // holds 2^64 − 1 and its negatives

// Most threads --threads may ask for.
inline constexpr long long max_threads = 65536;

inline std::string number_text(double x) {
  std::ostringstream s;
  s.precision(10);
  s << x;
  return s.str();
}

// A decimal whole number with an optional sign, in [lo, hi] (as a signed 128-bit value, so
// 2^64 − 1 is in reach for seeds and -5 stays -5).
inline std::string parse_whole(const std::string& text, wide_int lo, wide_int hi, wide_int& value) {
  std::size_t k = text.empty() ? 0 : (text[0] == '-' || text[0] == '+') ? 1 : 0;
  bool digits = k < text.size();
  for (std::size_t i = k; i < text.size(); ++i) digits = digits && text[i] >= '0' && text[i] <= '9';
  auto range = [&] {
    auto s = [](wide_int v) {
      std::string out;
      const bool negative = v < 0;
      for (auto u = static_cast<unsigned long long>(negative ? -v : v); out.empty() || u > 0; u /= 10) out.insert(out.begin(), char('0' + u % 10));
      return negative ? "-" + out : out;
    };
    return "give a whole number from " + s(lo) + " to " + s(hi);
  };
  if (!digits) return "'" + text + "' is not a whole number: " + range();
  wide_int v = 0;
  for (std::size_t i = k; i < text.size(); ++i) {
    v = 10 * v + (text[i] - '0');
    if (v > hi + 1 && v > -(lo - 1)) return text + " is out of range: " + range();  // stops the growth
  }
  if (text[0] == '-') v = -v;
  if (v < lo || v > hi) return text + " is out of range: " + range();
  value = v;
  return {};
}

enum class Bound { open, closed };

// A finite decimal real (no nan, no inf, no hexadecimal) in the interval lo..hi.
inline std::string parse_real(const std::string& text, double lo, Bound lo_kind, double hi, Bound hi_kind, double& value) {
  const std::string interval = (lo_kind == Bound::open ? "(" : "[") + number_text(lo) + ", " +
                               (hi == std::numeric_limits<double>::max() ? std::string("inf") : number_text(hi)) +
                               (hi_kind == Bound::open || hi == std::numeric_limits<double>::max() ? ")" : "]");
  const char* b = text.data();
  const char* e = text.data() + text.size();
  if (b != e && *b == '+') ++b;
  double x = 0;
  const auto r = std::from_chars(b, e, x, std::chars_format::general);
  if (b == e || r.ptr != e || (r.ec != std::errc() && r.ec != std::errc::result_out_of_range) || !std::isfinite(x))
    return "'" + text + "' is not a finite number: give a number in " + interval;
  if (r.ec == std::errc::result_out_of_range) return text + " is beyond what a double holds: give a number in " + interval;
  const bool above_lo = lo_kind == Bound::open ? x > lo : x >= lo;
  const bool below_hi = hi_kind == Bound::open ? x < hi : x <= hi;
  if (!above_lo || !below_hi) return text + " is out of range: give a number in " + interval;
  value = x;
  return {};
}

// Items separated by commas or blanks ("0.5,1,2", "0.5 1 2", "0.5, 1"), each a positive finite
// number; an empty item (",1", "1,,2", "1,") is an error.
inline std::string parse_positive_list(const std::string& text, std::vector<double>& values) {
  values.clear();
  std::vector<std::string> items;
  std::istringstream fields(text);
  std::size_t count = 0;
  for (std::string field; std::getline(fields, field, ',');) {
    ++count;
    std::istringstream tokens(field);
    std::size_t before = items.size();
    for (std::string token; tokens >> token;) items.push_back(token);
    if (items.size() == before) return "'" + text + "' has an empty item: give numbers separated by commas, e.g. 0.5,1,2";
  }
  if (count == 0 || text.back() == ',') return "'" + text + "' has an empty item: give numbers separated by commas, e.g. 0.5,1,2";
  for (const std::string& item : items) {
    double x = 0;
    const std::string problem = parse_real(item, 0.0, Bound::open, std::numeric_limits<double>::max(), Bound::closed, x);
    if (!problem.empty()) return "item " + problem;
    values.push_back(x);
  }
  return {};
}

// "inf" / "infinity" (any case) or a finite number ≥ 1.
inline std::string parse_ratio(const std::string& text, double& value) {
  std::string t = text;
  for (char& ch : t) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  if (t == "inf" || t == "infinity") {
    value = std::numeric_limits<double>::infinity();
    return {};
  }
  const std::string problem = parse_real(text, 1.0, Bound::closed, std::numeric_limits<double>::max(), Bound::closed, value);
  return problem.empty() ? problem : problem + " or inf";
}

// A whole number in [lo, hi]; the value is written back in decimal for CLI11 to convert, so
// give it to Option::transform (Option::check hands validators a copy).
inline CLI::Validator integer(long long lo, long long hi) {
  return CLI::Validator(
      [lo, hi](std::string& text) {
        wide_int v = 0;
        std::string problem = parse_whole(text, lo, hi, v);
        if (problem.empty()) text = std::to_string(static_cast<long long>(v));
        return problem;
      },
      "INT in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
}

// A seed: a whole number from 0 to 2^64 − 1.
inline CLI::Validator seed() {
  return CLI::Validator(
      [](std::string& text) {
        wide_int v = 0;
        std::string problem = parse_whole(text, 0, static_cast<wide_int>(std::numeric_limits<std::uint64_t>::max()), v);
        if (problem.empty()) text = std::to_string(static_cast<std::uint64_t>(v));
        return problem;
      },
      "INT in [0, 2^64-1]");
}

inline CLI::Validator real(double lo, Bound lo_kind, double hi, Bound hi_kind) {
  return CLI::Validator(
      [=](std::string& text) {
        double x = 0;
        return parse_real(text, lo, lo_kind, hi, hi_kind, x);
      },
      "NUMBER");
}

inline CLI::Validator positive_list() {
  return CLI::Validator(
      [](std::string& text) {
        std::vector<double> v;
        return parse_positive_list(text, v);
      },
      "LIST");
}

inline CLI::Validator ratio() {
  return CLI::Validator(
      [](std::string& text) {
        double x = 0;
        return parse_ratio(text, x);
      },
      "NUMBER >= 1 or inf");
}

// An output file: refused at once if it exists and is not a regular file (a folder, a device).
inline CLI::Validator output_file() {
  return CLI::Validator(
      [](std::string& text) -> std::string {
        if (text.empty()) return "give a file name";
        try {
          io::check_output_path(text);
        } catch (const std::exception& e) {
          return e.what();
        }
        return {};
      },
      "FILE");
}

// An output folder: refused at once if it exists and is not a folder.
inline CLI::Validator output_folder() {
  return CLI::Validator(
      [](std::string& text) -> std::string {
        if (text.empty()) return "give a folder name";
        std::error_code ec;
        const auto st = std::filesystem::status(text, ec);
        if (std::filesystem::exists(st) && !std::filesystem::is_directory(st)) return text + " exists and is not a folder";
        return {};
      },
      "DIR");
}

}  // namespace resos::app::checks
