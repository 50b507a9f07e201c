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
                   "std(d)/mean(d) >= 0.05) | on | off (default off)")
      ->check(CLI::IsMember({"auto", "on", "off"}));
}

inline kernels::ContactLaw parse_contact_law(const std::string& a) {
  if (a == "weighted") return kernels::ContactLaw::weighted;
  if (a == "plain") return kernels::ContactLaw::plain;
  throw std::invalid_argument("--contact-law " + a + ": use weighted or plain");
}

// --contact-law weighted|plain, the same on every command that packs (read with parse_contact_law).
inline CLI::Option* add_contact_law_option(CLI::App* cmd, std::string& value) {
  return cmd
      ->add_option("--contact-law", value,
                   "overlap energy: weighted (pair stiffness grows with the pair's effective radius, so large and small "
                   "spheres deform alike; the default) | plain (U = sum of (1 - r/(R_i+R_j))^2, DESIGN 9; looser for broad "
                   "PSDs)")
      ->check(CLI::IsMember({"weighted", "plain"}));
}

}  // namespace resos::app
