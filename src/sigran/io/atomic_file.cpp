// Whole-file atomic writes (see atomic_file.hpp).
#include "sigran/io/atomic_file.hpp"

#include <fmt/format.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <stdexcept>
#include <string>
#include <system_error>

namespace sigran {

namespace fs = std::filesystem;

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
  fs::rename(part, path, ec);
  if (ec) {
    const std::string why = ec.message();
    fs::remove(part, ec);
    throw std::runtime_error(
        fmt::format("cannot rename '{}' to '{}': {}", part.string(), path.string(), why));
  }
}

}  // namespace sigran
