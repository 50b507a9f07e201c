// The report's systematic-error figures come from data/systematic_error.json (embedded at build
// time), and each error figure agrees with the estimate and measurement it is quoted from.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <string>

#include <nlohmann/json.hpp>

#include "io/json_file.hpp"
#include "resos/systematic_error.hpp"

using namespace resos;

namespace {

nlohmann::json data_file() { return io::read_json_file(std::string(RESOS_SOURCE_DIR) + "/data/systematic_error.json"); }

}  // namespace

TEST_CASE("systematic_error: the embedded figures are the data file's") {
  const nlohmann::json j = data_file();
  const auto errors = systematic_errors();
  REQUIRE(errors.size() == j.at("errors").size());
  for (std::size_t k = 0; k < errors.size(); ++k) {
    const auto& e = j.at("errors")[k];
    CAPTURE(k);
    CHECK(std::string(errors[k].group) == e.at("group").get<std::string>());
    CHECK(std::string(errors[k].mixture) == e.at("mixture").get<std::string>());
    CHECK(errors[k].n == e.at("n").get<double>());
    CHECK(errors[k].points == e.at("points").get<double>());
    // The figure as quoted, from the estimate and the measured density it compares.
    const double measured_points = 100.0 * (e.at("estimate").get<double>() - e.at("measured").get<double>());
    CHECK(std::abs(measured_points - errors[k].points) <= 0.051);
    for (const char* key : {"commit", "command", "result"}) CHECK_FALSE(e.at(key).get<std::string>().empty());
  }
  const auto window = window_effects();
  REQUIRE(window.size() == j.at("window").size());
  for (std::size_t k = 0; k < window.size(); ++k) {
    CHECK(window[k].points == j.at("window")[k].at("points").get<double>());
    CHECK(std::string(window[k].what) == j.at("window")[k].at("what").get<std::string>());
  }
}

TEST_CASE("systematic_error: the report's line and the window note are built from the figures") {
  CHECK(points_text(0.5) == "0.5");
  CHECK(points_text(1.0) == "1.0");
  CHECK(points_text(0.25) == "0.25");
  // The line as the report prints it, each figure from the data file.
  CHECK(systematic_error_line() ==
        "systematic error, not in the ±: the Fuller glass-bead estimates of this engine lie above the measured densities by 0.8 to 1.7 points with "
        "the default samples (N = 50 000 raised to d_max/L 0.2), 0.5 to 1.7 at N = 10^6 (with --accuracy fast and N = 10^6 by 0.1 to 0.9) "
        "(bench/README.md; docs/method.md, \"Choosing N\")");
  const std::string line = systematic_error_line();
  // Each group's smallest and largest figure is quoted.
  for (const auto& e : systematic_errors()) {
    double lo = e.points, hi = e.points;
    for (const auto& other : systematic_errors())
      if (std::string(other.group) == e.group) lo = std::min(lo, other.points), hi = std::max(hi, other.points);
    if (e.points == lo || e.points == hi) CHECK(line.find(points_text(e.points)) != std::string::npos);
  }
  CHECK(window_effect_text() ==
        "Fuller3 by 0.9 points when its coarsest beads enter, the wide example by about 1.2 points per doubling of rho: bench/README.md");
}
