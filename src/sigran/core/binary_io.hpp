// Byte-exact binary serialisation for checkpoints: a writer that appends to a string and a reader that
// refuses to run past its end. Values are stored as their in-memory bytes (this machine's layout), so a
// state read back is bit-identical to the one written; a checkpoint is for resuming on the same build
// and machine kind, not an exchange format.
#pragma once

#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

namespace sigran {

class BinaryWriter {
 public:
  template <class T>
  void put(const T& value) {
    static_assert(std::is_trivially_copyable_v<T>);
    bytes_.append(reinterpret_cast<const char*>(&value), sizeof(T));
  }
  template <class T>
  void put(const std::vector<T>& values) {
    static_assert(std::is_trivially_copyable_v<T>);
    put<std::uint64_t>(values.size());
    bytes_.append(reinterpret_cast<const char*>(values.data()), values.size() * sizeof(T));
  }
  void put(const std::vector<bool>& values) {
    put<std::uint64_t>(values.size());
    for (bool b : values) put<std::uint8_t>(b ? 1 : 0);
  }
  void put(const std::string& s) {
    put<std::uint64_t>(s.size());
    bytes_.append(s);
  }
  const std::string& bytes() const { return bytes_; }
  std::string take() { return std::move(bytes_); }

 private:
  std::string bytes_;
};

class BinaryReader {
 public:
  // `what` names the source in errors (e.g. the checkpoint's path).
  BinaryReader(std::string_view bytes, std::string what) : bytes_(bytes), what_(std::move(what)) {}

  template <class T>
  T get() {
    static_assert(std::is_trivially_copyable_v<T>);
    T value;
    std::memcpy(&value, take(sizeof(T)), sizeof(T));
    return value;
  }
  template <class T>
  void get(T& value) {
    value = get<T>();
  }
  template <class T>
  void get(std::vector<T>& values) {
    static_assert(std::is_trivially_copyable_v<T>);
    const auto n = get<std::uint64_t>();
    if (n > (bytes_.size() - pos_) / (sizeof(T) > 0 ? sizeof(T) : 1)) fail("an array longer than the file");
    values.resize(n);
    if (n > 0) std::memcpy(values.data(), take(n * sizeof(T)), n * sizeof(T));
  }
  void get(std::vector<bool>& values) {
    const auto n = get<std::uint64_t>();
    if (n > bytes_.size() - pos_) fail("an array longer than the file");
    values.resize(n);
    for (std::size_t k = 0; k < n; ++k) values[k] = get<std::uint8_t>() != 0;
  }
  void get(std::string& s) {
    const auto n = get<std::uint64_t>();
    if (n > bytes_.size() - pos_) fail("a string longer than the file");
    s.assign(take(n), n);
  }
  bool at_end() const { return pos_ == bytes_.size(); }
  std::size_t position() const { return pos_; }
  [[noreturn]] void fail(const std::string& why) const {
    throw std::runtime_error(what_ + ": " + why + " at byte " + std::to_string(pos_));
  }

 private:
  const char* take(std::size_t n) {
    if (n > bytes_.size() - pos_) fail("truncated");
    const char* p = bytes_.data() + pos_;
    pos_ += n;
    return p;
  }
  std::string_view bytes_;
  std::string what_;
  std::size_t pos_ = 0;
};

}  // namespace sigran
