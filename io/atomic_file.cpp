#include "io/atomic_file.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>
#include <system_error>

namespace resos::io {

namespace fs = std::filesystem;

namespace {

const char* kind_of(fs::file_type type) {
  switch (type) {
    case fs::file_type::directory: return "a folder";
    case fs::file_type::character: return "a character device";
    case fs::file_type::block: return "a block device";
    case fs::file_type::fifo: return "a FIFO";
    case fs::file_type::socket: return "a socket";
    default: return "not a regular file";
  }
}

[[noreturn]] void fail_errno(const fs::path& path, const std::string& step, int error) {
  throw std::runtime_error("cannot write " + path.string() + ": " + step + ": " + std::strerror(error));
}

}  // namespace

fs::path temporary_path(const fs::path& path) {
  auto tmp = path;
  tmp += ".tmp" + std::to_string(::getpid());
  return tmp;
}

void check_output_path(const fs::path& path) {
  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);
  if (ec && st.type() != fs::file_type::not_found) throw std::runtime_error("cannot write " + path.string() + ": " + ec.message());
  if (st.type() == fs::file_type::not_found || st.type() == fs::file_type::regular) return;
  throw std::runtime_error("cannot write " + path.string() + ": it exists and is " + kind_of(st.type()) +
                           ", not a regular file (give a file name)");
}

void write_atomically(const fs::path& path, const std::function<void(const fs::path&)>& write) {
  check_output_path(path);
  const auto tmp = temporary_path(path);
  try {
    write(tmp);
  } catch (...) {
    std::error_code ignored;
    fs::remove(tmp, ignored);
    throw;
  }
  if (::rename(tmp.c_str(), path.c_str()) != 0) {
    const int error = errno;
    std::error_code ignored;
    fs::remove(tmp, ignored);
    fail_errno(path, "renaming " + tmp.string() + " into place", error);
  }
}

void write_text_atomically(const fs::path& path, const std::string& text) {
  write_atomically(path, [&](const fs::path& tmp) {
    const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (fd < 0) fail_errno(path, "creating " + tmp.string(), errno);
    for (std::size_t done = 0; done < text.size();) {
      const ssize_t n = ::write(fd, text.data() + done, text.size() - done);
      if (n < 0 && errno == EINTR) continue;
      if (n < 0) {
        const int error = errno;
        ::close(fd);
        fail_errno(path, "writing " + tmp.string(), error);
      }
      done += static_cast<std::size_t>(n);
    }
    if (::close(fd) != 0) fail_errno(path, "closing " + tmp.string(), errno);
  });
}

}  // namespace resos::io
