// Whole-file writes that never leave a truncated file under the real name: the content goes to
// NAME.part, which is renamed to NAME only once complete (a crash or a full disk leaves at most a .part).
#pragma once

#include <filesystem>
#include <initializer_list>
#include <string_view>

namespace sigran {

// Writes the pieces, in order, as the file `path`. Throws std::runtime_error naming the file and the
// reason; the .part is removed on failure.
void write_atomically(const std::filesystem::path& path, std::initializer_list<std::string_view> pieces);

}  // namespace sigran
