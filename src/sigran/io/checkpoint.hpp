// Checkpoint files: a payload (binary_io.hpp) framed by a magic, a version, its length and a checksum,
// written atomically (NAME.part, then renamed over NAME: the previous checkpoint stays whole until the new
// one is complete), so that a run killed while writing resumes from the previous one.
#pragma once

#include <filesystem>
#include <stdexcept>
#include <string>

namespace sigran {

// A run stopped on request after writing its checkpoint (a signal, or a test's stop request).
struct Interrupted : std::runtime_error {
  using std::runtime_error::runtime_error;
};

void write_checkpoint(const std::filesystem::path& path, const std::string& payload);

// The payload of a checkpoint file. Throws std::runtime_error naming the file when it is missing,
// truncated, of another format or version, or fails its checksum.
std::string read_checkpoint(const std::filesystem::path& path);

}  // namespace sigran
