// Checkpoint framing (see checkpoint.hpp): "SIGRANCK", version, payload length, FNV-1a 64 of the payload.
#include "sigran/io/checkpoint.hpp"

#include <cstdint>
#include <cstring>
#include <fstream>
#include <iterator>
#include <stdexcept>

#include "sigran/io/atomic_file.hpp"

namespace sigran {

namespace {

constexpr char kMagic[8] = {'S', 'I', 'G', 'R', 'A', 'N', 'C', 'K'};
constexpr std::uint32_t kVersion = 1;
constexpr std::size_t kHeader = sizeof kMagic + sizeof(std::uint32_t) + 2 * sizeof(std::uint64_t);

std::uint64_t fnv1a(const std::string& bytes) {
  std::uint64_t h = 0xcbf29ce484222325ull;
  for (unsigned char c : bytes) {
    h ^= c;
    h *= 0x100000001b3ull;
  }
  return h;
}

}  // namespace

void write_checkpoint(const std::filesystem::path& path, const std::string& payload) {
  std::string header(kHeader, '\0');
  const std::uint64_t size = payload.size(), sum = fnv1a(payload);
  std::memcpy(header.data(), kMagic, sizeof kMagic);
  std::memcpy(header.data() + 8, &kVersion, sizeof kVersion);
  std::memcpy(header.data() + 12, &size, sizeof size);
  std::memcpy(header.data() + 20, &sum, sizeof sum);
  write_atomically(path, {header, payload});
}

std::string read_checkpoint(const std::filesystem::path& path) {
  const std::string what = "checkpoint " + path.string();
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(what + ": cannot be read");
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (bytes.size() < kHeader || std::memcmp(bytes.data(), kMagic, sizeof kMagic) != 0)
    throw std::runtime_error(what + ": not a SiGran checkpoint");
  std::uint32_t version = 0;
  std::uint64_t size = 0, sum = 0;
  std::memcpy(&version, bytes.data() + 8, sizeof version);
  std::memcpy(&size, bytes.data() + 12, sizeof size);
  std::memcpy(&sum, bytes.data() + 20, sizeof sum);
  if (version != kVersion)
    throw std::runtime_error(what + ": format version " + std::to_string(version) + ", this build reads " +
                             std::to_string(kVersion));
  if (bytes.size() - kHeader != size)
    throw std::runtime_error(what + ": truncated (" + std::to_string(bytes.size() - kHeader) + " of " +
                             std::to_string(size) + " bytes)");
  bytes.erase(0, kHeader);  // in place: a full-scale checkpoint is gigabytes
  if (fnv1a(bytes) != sum) throw std::runtime_error(what + ": checksum mismatch (damaged file)");
  return bytes;
}

}  // namespace sigran
