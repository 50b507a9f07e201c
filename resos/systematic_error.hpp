#pragma once
// The systematic errors measured on the Fuller glass beads and the boundary window's effect
// (bench/README.md), as the estimate report quotes them. The figures live in
// data/systematic_error.json, embedded at build time; nothing here is typed in by hand.
#include <span>
#include <string>

#include "resos/systematic_error_data.hpp"

namespace resos {

std::span<const systematic_error_data::Error> systematic_errors();
std::span<const systematic_error_data::WindowEffect> window_effects();

// The report's line: the ± of an estimate is statistical only.
std::string systematic_error_line();
// What a wider window did to the benchmark mixtures (the boundary-window note).
std::string window_effect_text();

// A figure in points as quoted: the shortest of 1 to 3 decimals that gives the value (1.0, 0.25).
std::string points_text(double points);

}  // namespace resos
