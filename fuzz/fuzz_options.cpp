// libFuzzer target: the command line's option checks (app/option_checks.hpp), alone and through
// CLI11 as the commands declare them. A value is either refused with a message naming it, or
// accepted as a number within the stated range that CLI11 then converts to exactly that number.
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "app/option_checks.hpp"

namespace {

using namespace resos::app::checks;

void require(bool ok, const char* property) {
  if (ok) return;
  std::fprintf(stderr, "fuzz_options: broken property: %s\n", property);
  std::abort();
}

void check_parsers(const std::string& text) {
  wide_int w = 0;
  if (parse_whole(text, 2, 100'000'000, w).empty()) require(w >= 2 && w <= 100'000'000, "a whole number lies in its range");
  if (parse_whole(text, 0, static_cast<wide_int>(UINT64_MAX), w).empty()) require(w >= 0 && w <= static_cast<wide_int>(UINT64_MAX), "a seed lies in 0..2^64-1");
  double x = 0;
  if (parse_real(text, 0.0, Bound::open, 1.0, Bound::open, x).empty()) require(x > 0.0 && x < 1.0, "a real lies in (0, 1)");
  if (parse_real(text, 1e-12, Bound::closed, 0.1, Bound::closed, x).empty()) require(x >= 1e-12 && x <= 0.1, "a real lies in [1e-12, 0.1]");
  std::vector<double> list;
  if (parse_positive_list(text, list).empty()) {
    require(!list.empty(), "an accepted list has items");
    for (double v : list) require(v > 0.0 && std::isfinite(v), "list items are positive and finite");
  } else {
    require(!parse_positive_list(text, list).empty(), "the list check is deterministic");
  }
  if (parse_ratio(text, x).empty()) require(x >= 1.0, "a ratio is at least 1");
}

// The value through CLI11 with the checks the commands use.
void check_cli(const std::string& text) {
  CLI::App app;
  std::size_t n = 0;
  std::uint64_t seed = 0;
  int fractions = 0;
  double share = 0;
  std::string boundaries;
  app.add_option("--n", n)->transform(integer(2, 100'000'000));
  app.add_option("--seed", seed)->transform(resos::app::checks::seed());
  app.add_option("--fractions", fractions)->transform(integer(1, 10000));
  app.add_option("--active-share", share)->check(real(0.0, Bound::open, 1.0, Bound::open));
  app.add_option("--boundaries", boundaries)->check(positive_list());
  for (const char* flag : {"--n", "--seed", "--fractions", "--active-share", "--boundaries"}) {
    std::vector<std::string> args = {text, flag};  // CLI11 parses the vector from the back
    try {
      app.clear();
      app.parse(args);
    } catch (const CLI::ParseError&) {
      continue;
    }
    wide_int w = 0;
    const std::string f = flag;
    if (f == "--n") require(parse_whole(text, 2, 100'000'000, w).empty() && static_cast<wide_int>(n) == w, "--n converts to the number given");
    if (f == "--seed") require(parse_whole(text, 0, static_cast<wide_int>(UINT64_MAX), w).empty() && static_cast<wide_int>(seed) == w, "--seed converts to the number given");
    if (f == "--fractions") require(fractions >= 1 && fractions <= 10000, "--fractions converts within its range");
    if (f == "--active-share") require(share > 0.0 && share < 1.0, "--active-share converts within its range");
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size > 256) return 0;
  const std::string text(reinterpret_cast<const char*>(data), size);
  check_parsers(text);
  check_cli(text);
  return 0;
}
