#pragma once
// Engine settings that `pack` and `estimate` both take on the command line.
#include <CLI/CLI.hpp>

#include <stdexcept>
#include <string>

#include "kernels/packing.hpp"

namespace resos::app {

inline kernels::Device parse_device(const std::string& d) {
  if (d == "cpu") return kernels::Device::cpu;
  if (d == "gpu") return kernels::Device::gpu;
  if (d == "auto") return kernels::Device::automatic;
  throw std::invalid_argument("--device " + d + ": use cpu, gpu or auto");
}

inline kernels::Anneal parse_anneal(const std::string& a) {
  if (a == "auto") return kernels::Anneal::automatic;
  if (a == "on") return kernels::Anneal::on;
  if (a == "off") return kernels::Anneal::off;
  throw std::invalid_argument("--anneal " + a + ": use auto, on or off");
}

// --anneal auto|on|off, the same on every command that packs (read with parse_anneal).
inline CLI::Option* add_anneal_option(CLI::App* cmd, std::string& value) {
  return cmd
      ->add_option("--anneal", value,
                   "annealed settle (slow deflation from larger overlaps, for spheres of several sizes): auto (on when "
                   "std(d)/mean(d) >= 0.05) | on | off (default auto)")
      ->check(CLI::IsMember({"auto", "on", "off"}));
}

}  // namespace resos::app
