#pragma once
// Engine settings that `pack` and `estimate` both take on the command line.
#include <CLI/CLI.hpp>

#include <initializer_list>
#include <stdexcept>
#include <string>
#include <utility>

#include "kernels/packing.hpp"

namespace resos::app {

// The value of a flag that takes one of a fixed set of names.
template <class T>
T parse_choice(const std::string& flag, const std::string& value, std::initializer_list<std::pair<const char*, T>> choices) {
  std::string names;
  for (const auto& [name, choice] : choices) {
    if (value == name) return choice;
    names += (names.empty() ? "" : ", ") + std::string(name);
  }
  throw std::invalid_argument(flag + " " + value + ": use one of " + names);
}

inline kernels::Device parse_device(const std::string& d) {
  return parse_choice<kernels::Device>("--device", d, {{"cpu", kernels::Device::cpu}, {"gpu", kernels::Device::gpu}, {"auto", kernels::Device::automatic}});
}

inline kernels::Anneal parse_anneal(const std::string& a) {
  return parse_choice<kernels::Anneal>("--anneal", a, {{"auto", kernels::Anneal::automatic}, {"on", kernels::Anneal::on}, {"off", kernels::Anneal::off}});
}

inline kernels::ContactLaw parse_contact_law(const std::string& a) {
  return parse_choice<kernels::ContactLaw>("--contact-law", a, {{"weighted", kernels::ContactLaw::weighted}, {"plain", kernels::ContactLaw::plain}});
}

inline kernels::Accuracy parse_accuracy(const std::string& a) {
  return parse_choice<kernels::Accuracy>("--accuracy", a, {{"fast", kernels::Accuracy::fast}, {"standard", kernels::Accuracy::standard}, {"fine", kernels::Accuracy::fine}});
}

// --accuracy fast|standard|fine, the same on every command that packs (read with parse_accuracy).
inline CLI::Option* add_accuracy_option(CLI::App* cmd, std::string& value) {
  return cmd
      ->add_option("--accuracy", value,
                   "protocol preset: fast (the first valid state after the settle, no refinement) | standard (bisection to "
                   "5e-4 of the density; the default) | fine (slower growth, bisection to 1e-4); bench/README.md has the "
                   "time against error")
      ->check(CLI::IsMember({"fast", "standard", "fine"}));
}

// --anneal auto|on|off, the same on every command that packs (read with parse_anneal).
inline CLI::Option* add_anneal_option(CLI::App* cmd, std::string& value) {
  return cmd
      ->add_option("--anneal", value,
                   "annealed settle (slow deflation from larger overlaps, for spheres of several sizes): auto (on when "
                   "std(d)/mean(d) >= 0.05) | on | off (default off)")
      ->check(CLI::IsMember({"auto", "on", "off"}));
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
