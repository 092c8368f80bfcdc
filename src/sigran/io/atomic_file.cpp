// Whole-file atomic writes (see atomic_file.hpp).
#include "sigran/io/atomic_file.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <stdexcept>
#include <string>
#include <system_error>

namespace sigran {

namespace fs = std::filesystem;

namespace {
void sync_path(const fs::path& p) {
  const int fd = ::open(p.c_str(), O_RDONLY);
  if (fd < 0) return;  // best effort: the data are written, only their durability is not ensured
  ::fsync(fd);
  ::close(fd);
}
}  // namespace

void write_atomically(const fs::path& path, std::initializer_list<std::string_view> pieces) {
  fs::path part = path;
  part += ".part";
  std::error_code ec;
  {
    std::ofstream out(part, std::ios::binary | std::ios::trunc);
    if (!out)
      throw std::runtime_error(
          fmt::format("cannot open '{}' for writing: {}", part.string(), std::strerror(errno)));
    for (std::string_view s : pieces) out.write(s.data(), static_cast<std::streamsize>(s.size()));
    out.close();
    if (!out) {
      const std::string why = std::strerror(errno);
      fs::remove(part, ec);
      throw std::runtime_error(fmt::format("cannot write '{}': {}", part.string(), why));
    }
  }
  // On disk before the rename, and the rename itself after: a power loss then leaves the old file or
  // the new one, never an empty one under the real name (a killed process needs none of this).
  sync_path(part);
  fs::rename(part, path, ec);
  if (!ec) sync_path(path.has_parent_path() ? path.parent_path() : fs::path("."));
  if (ec) {
    const std::string why = ec.message();
    fs::remove(part, ec);
    throw std::runtime_error(
        fmt::format("cannot rename '{}' to '{}': {}", part.string(), path.string(), why));
  }
}

}  // namespace sigran
