#pragma once
// Outputs are written under a temporary name in the same folder and renamed into place, so an
// interrupted run never leaves a truncated file under the final name.
#include <filesystem>
#include <functional>
#include <string>

namespace resos::io {

// The temporary name used for `path` (same folder, so rename is atomic).
std::filesystem::path temporary_path(const std::filesystem::path& path);

// Throws std::runtime_error ("cannot write PATH: ...") if `path` exists and is not a regular
// file (a folder, a device, a FIFO, a socket): the rename would replace it. A symbolic link
// is judged by what it points to.
void check_output_path(const std::filesystem::path& path);

// Calls write(tmp) to produce the file at a temporary path, then renames it to `path`, after
// check_output_path. If write throws, the temporary is removed and the exception propagates;
// a failed rename is reported with its own errno text.
void write_atomically(const std::filesystem::path& path, const std::function<void(const std::filesystem::path&)>& write);

// Writes text to `path` atomically; a failed step (create, write, close) is reported with its
// errno text.
void write_text_atomically(const std::filesystem::path& path, const std::string& text);

}  // namespace resos::io
