#pragma once
// The one number formatter of the CLI's tables and reports: %g with a given number of
// significant digits, "-" for NaN (nothing measured) and "inf".
#include <cmath>
#include <cstdio>
#include <string>

namespace resos::app {

inline std::string g(double x, int precision = 4) {
  if (std::isnan(x)) return "-";
  if (std::isinf(x)) return "inf";
  char b[64];
  std::snprintf(b, sizeof b, "%.*g", precision, x);
  return b;
}

}  // namespace resos::app
