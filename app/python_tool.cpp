#include "app/python_tool.hpp"

#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <stdexcept>

extern char** environ;

namespace resos::app {

std::filesystem::path plot_script(const std::string& name) {
  const char* dir = std::getenv("RESOS_PLOT_DIR");
  std::filesystem::path path = std::filesystem::path(dir != nullptr && *dir != '\0' ? dir : RESOS_PLOT_DIR) / name;
  if (!std::filesystem::is_regular_file(path))
    throw std::runtime_error("plot script " + path.string() + " not found (set RESOS_PLOT_DIR to the plot/ folder of the sources)");
  return path;
}

int run_python(const std::filesystem::path& script, const std::vector<std::string>& args) {
  const char* python_env = std::getenv("RESOS_PYTHON");
  const std::string python = python_env != nullptr && *python_env != '\0' ? python_env : "/usr/bin/python3";
  std::vector<std::string> words{python, script.string()};
  words.insert(words.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (std::string& w : words) argv.push_back(w.data());
  argv.push_back(nullptr);
  pid_t pid = 0;
  const int err = posix_spawn(&pid, python.c_str(), nullptr, nullptr, argv.data(), environ);
  if (err != 0)
    throw std::runtime_error("cannot run " + python + ": " + std::strerror(err) +
                             " (the diagrams need python3-matplotlib: bash scripts/install-deps.sh)");
  int status = 0;
  while (waitpid(pid, &status, 0) < 0)
    if (errno != EINTR) throw std::runtime_error(std::string("waiting for ") + python + ": " + std::strerror(errno));
  if (WIFEXITED(status)) return WEXITSTATUS(status);
  return WIFSIGNALED(status) ? 128 + WTERMSIG(status) : 1;
}

}  // namespace resos::app
