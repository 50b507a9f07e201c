#pragma once
// Engine settings that `pack` and `estimate` both take on the command line.
#include <CLI/CLI.hpp>

#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "kernels/packing.hpp"

namespace resos::app {

// A flag that takes one of a fixed set of names: one table serves the CLI check and the parse.
template <class T>
using Choices = std::vector<std::pair<std::string, T>>;

template <class T>
T parse_choice(const std::string& flag, const std::string& value, const Choices<T>& choices) {
  std::string names;
  for (const auto& [name, choice] : choices) {
    if (value == name) return choice;
    names += (names.empty() ? "" : ", ") + name;
  }
  throw std::invalid_argument(flag + " " + value + ": use one of " + names);
}

template <class T>
CLI::Option* add_choice_option(CLI::App* cmd, const std::string& flag, std::string& value, const std::string& help,
                               const Choices<T>& choices) {
  std::vector<std::string> names;
  for (const auto& choice : choices) names.push_back(choice.first);
  return cmd->add_option(flag, value, help)->check(CLI::IsMember(names));
}

inline const Choices<kernels::Device> device_choices{
    {"cpu", kernels::Device::cpu}, {"gpu", kernels::Device::gpu}, {"auto", kernels::Device::automatic}};
inline const Choices<kernels::Anneal> anneal_choices{
    {"auto", kernels::Anneal::automatic}, {"on", kernels::Anneal::on}, {"off", kernels::Anneal::off}};
inline const Choices<kernels::ContactLaw> contact_law_choices{
    {"weighted", kernels::ContactLaw::weighted}, {"plain", kernels::ContactLaw::plain}};
inline const Choices<kernels::Accuracy> accuracy_choices{
    {"fast", kernels::Accuracy::fast}, {"standard", kernels::Accuracy::standard}, {"fine", kernels::Accuracy::fine}};

inline kernels::Device parse_device(const std::string& d) { return parse_choice("--device", d, device_choices); }
inline kernels::Anneal parse_anneal(const std::string& a) { return parse_choice("--anneal", a, anneal_choices); }
inline kernels::ContactLaw parse_contact_law(const std::string& a) { return parse_choice("--contact-law", a, contact_law_choices); }
inline kernels::Accuracy parse_accuracy(const std::string& a) { return parse_choice("--accuracy", a, accuracy_choices); }

// The same options on every command that packs (read with the parse_* above).
inline CLI::Option* add_accuracy_option(CLI::App* cmd, std::string& value) {
  return add_choice_option(cmd, "--accuracy", value,
                           "protocol preset: fast (the first valid state after the settle, no refinement) | standard "
                           "(bisection to 5e-4 of the density; the default) | fine (slower growth, bisection to 1e-4); "
                           "bench/README.md has the time against error",
                           accuracy_choices);
}

inline CLI::Option* add_device_option(CLI::App* cmd, std::string& value) {
  return add_choice_option(cmd, "--device", value, "where the kernels run: cpu | gpu | auto (default cpu)", device_choices);
}

inline CLI::Option* add_anneal_option(CLI::App* cmd, std::string& value) {
  return add_choice_option(cmd, "--anneal", value,
                           "annealed settle (slow deflation from larger overlaps, for spheres of several sizes): auto (on "
                           "when std(d)/mean(d) >= 0.05) | on | off (default off)",
                           anneal_choices);
}

inline CLI::Option* add_contact_law_option(CLI::App* cmd, std::string& value) {
  return add_choice_option(cmd, "--contact-law", value,
                           "overlap energy: weighted (pair stiffness grows with the pair's effective radius, so large and "
                           "small spheres deform alike; the default) | plain (U = sum of (1 - r/(R_i+R_j))^2, docs/engine.md; "
                           "looser for broad PSDs)",
                           contact_law_choices);
}

}  // namespace resos::app
