#pragma once
// The diagrams are drawn by Python scripts in plot/ with matplotlib (Debian's python3-matplotlib,
// Agg backend): the C++ side finds a script and runs it as a child process.
#include <filesystem>
#include <string>
#include <vector>

namespace resos::app {

// plot/NAME in the source tree (the build records where), or under $RESOS_PLOT_DIR when set.
// Throws std::runtime_error naming the path when the script is not there.
std::filesystem::path plot_script(const std::string& name);

// Runs `python3 SCRIPT ARGS…` ($RESOS_PYTHON, default /usr/bin/python3: the interpreter that sees
// Debian's python3-matplotlib) and returns its exit status (128 + signal if it was killed).
// Throws std::runtime_error when the interpreter cannot be started.
int run_python(const std::filesystem::path& script, const std::vector<std::string>& args);

}  // namespace resos::app
