#pragma once
// One function per subcommand registers it on the CLI11 app (docs/cli.md).
#include <CLI/CLI.hpp>

#include <stdexcept>
#include <string>

namespace resos::app {

void add_pack_command(CLI::App& app);      // app/cmd_pack.cpp
void add_setup_command(CLI::App& app);     // app/cmd_estimate.cpp
void add_estimate_command(CLI::App& app);  // app/cmd_estimate.cpp
void add_models_command(CLI::App& app);    // app/cmd_models.cpp
void add_optimise_command(CLI::App& app);  // app/cmd_optimise.cpp
void add_plot_command(CLI::App& app);      // app/cmd_plot.cpp

// Caps OpenMP and oneTBB to the same thread count (never nested); 0 keeps the default.
// Returns the count in force.
int set_thread_count(int threads);

// A command stopped by SIGINT/SIGTERM once it kept what it had finished; `status` is the exit
// status, 128 + the signal (130 for Ctrl-C, 143 for SIGTERM).
struct Interrupted : std::runtime_error {
  Interrupted(const std::string& what, int exit_status) : std::runtime_error(what), status(exit_status) {}
  int status;
};

// A command whose helper (a plot script) failed and printed its own error: main returns `status`.
struct ExitStatus : std::runtime_error {
  explicit ExitStatus(int exit_status) : std::runtime_error("exit status " + std::to_string(exit_status)), status(exit_status) {}
  int status;
};

// The built-in example mixture used when no file is given.
const char* default_mixture_path();

}  // namespace resos::app
