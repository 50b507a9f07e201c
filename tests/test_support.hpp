#pragma once
// Helpers shared by the test files: scratch folders and whole-file reads.
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>

#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <string>

namespace resos_test {

// The ASan+UBSan build (RESOS_SANITIZE): its bits differ and its allocator keeps freed memory
// on purpose, so tests of golden bits and of resident memory skip there.
#if defined(RESOS_SANITIZE_BUILD)
constexpr bool sanitize_build = true;
#else
constexpr bool sanitize_build = false;
#endif

// A fresh folder under the system temp dir, unique per process and instance, removed with its
// contents at the end of the test.
struct TempDir {
  std::filesystem::path path;
  explicit TempDir(const std::string& tag = "tmp") {
    static int counter = 0;
    path = std::filesystem::temp_directory_path() /
           ("resos_test_" + tag + "_" + std::to_string(::getpid()) + "_" + std::to_string(counter++));
    std::filesystem::remove_all(path);
    std::filesystem::create_directories(path);
  }
  ~TempDir() {
    std::error_code ignored;
    std::filesystem::remove_all(path, ignored);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  // File names in the folder (to check that nothing, e.g. no temporary, was left behind).
  std::set<std::string> entries() const {
    std::set<std::string> names;
    for (const auto& e : std::filesystem::directory_iterator(path)) names.insert(e.path().filename().string());
    return names;
  }
};

inline std::string read_text(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// What a command printed and its exit status (-1 if it did not exit normally).
struct Run {
  int status = -1;
  std::string out, err;
};

// Runs a shell command with stdout and stderr captured to separate files in `dir`.
inline Run run(const std::string& command, const std::filesystem::path& dir) {
  const std::filesystem::path out = dir / ".stdout", err = dir / ".stderr";
  const int status = std::system((command + " > '" + out.string() + "' 2> '" + err.string() + "'").c_str());
  Run r;
  r.status = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.out = read_text(out);
  r.err = read_text(err);
  std::filesystem::remove(out);
  std::filesystem::remove(err);
  return r;
}

}  // namespace resos_test
