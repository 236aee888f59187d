#pragma once
// Output files appear whole or not at all: written to a temporary file in the same directory,
// flushed to disk, then renamed over the target.

#include <filesystem>
#include <string_view>

namespace wtsim::io {

// Throws std::runtime_error naming the path and the system error.
void write_file_atomically(const std::filesystem::path& path, std::string_view content);

}  // namespace wtsim::io
