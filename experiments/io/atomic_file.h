// Result files appear whole or not at all: written to a temporary name beside the target, flushed,
// then renamed over it (rename is atomic within a file system).
#pragma once

#include <filesystem>
#include <functional>
#include <ostream>
#include <string>

namespace tunebench {

// Calls write(stream) into a temporary file and renames it to `path`, creating parent folders.
// Throws std::runtime_error (naming the path) on any failure; the temporary is removed.
void WriteFileAtomically(const std::filesystem::path& path,
                         const std::function<void(std::ostream&)>& write);
void WriteFileAtomically(const std::filesystem::path& path, const std::string& content);

}  // namespace tunebench
