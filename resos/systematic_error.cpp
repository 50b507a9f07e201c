#include "resos/systematic_error.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <stdexcept>
#include <vector>

#include "resos/setup.hpp"

namespace resos {
namespace {

using systematic_error_data::Error;

std::vector<Error> group(const char* name) {
  std::vector<Error> out;
  for (const Error& e : systematic_errors())
    if (std::string(e.group) == name) out.push_back(e);
  if (out.empty()) throw std::logic_error(std::string("data/systematic_error.json has no error of group ") + name);
  return out;
}

// "0.6 to 2.4" over a group (one figure when they agree).
std::string range_text(const std::vector<Error>& g) {
  const auto [lo, hi] = std::minmax_element(g.begin(), g.end(), [](const Error& a, const Error& b) { return a.points < b.points; });
  if (lo->points == hi->points) return points_text(lo->points);
  return points_text(lo->points) + " to " + points_text(hi->points);
}

// "50 000", "10^6"
std::string n_text(double n) {
  const double decade = std::round(std::log10(n));
  if (n >= 1e6 && n == std::pow(10.0, decade)) return "10^" + std::to_string(static_cast<int>(decade));
  std::string digits = std::to_string(static_cast<long long>(n)), out;
  for (std::size_t k = 0; k < digits.size(); ++k) {
    if (k > 0 && (digits.size() - k) % 3 == 0) out += ' ';
    out += digits[k];
  }
  return out;
}

}  // namespace

std::span<const Error> systematic_errors() { return systematic_error_data::errors; }
std::span<const systematic_error_data::WindowEffect> window_effects() { return systematic_error_data::window_effects; }

std::string points_text(double points) {
  char text[32];
  for (int decimals = 1; decimals <= 3; ++decimals) {
    std::snprintf(text, sizeof text, "%.*f", decimals, points);
    if (std::strtod(text, nullptr) == points) return text;
  }
  return text;
}

std::string systematic_error_line() {
  const auto standard = group("standard_default"), large = group("standard_n1000000"), fast = group("fast_n1000000");
  return "systematic error, not in the ±: the Fuller glass-bead estimates of this engine lie above the measured densities by " + range_text(standard) +
         " points with the default samples (N = " + n_text(standard.front().n) + " raised to d_max/L " + points_text(default_box_target) + "), " +
         range_text(large) + " at N = " + n_text(large.front().n) + " (with --accuracy fast and N = " + n_text(fast.front().n) + " by " +
         range_text(fast) + ") (bench/README.md; docs/method.md, \"Choosing N\")";
}

std::string window_effect_text() {
  std::string out;
  for (const auto& w : window_effects()) {
    std::string what = w.what;
    const auto at = what.find("{points}");
    if (at != std::string::npos) what.replace(at, 8, points_text(w.points));
    out += (out.empty() ? "" : ", ") + what;
  }
  return out + ": bench/README.md";
}

}  // namespace resos
