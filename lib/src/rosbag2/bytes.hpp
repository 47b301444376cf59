#pragma once
// Little-endian byte reading and writing for the MCAP records. A Cursor never reads past its
// end: every read checks the bytes that are left first and throws an Error (kInvalidInput)
// naming `what` (file and record offset) otherwise.
#include <cstdint>
#include <cstring>
#include <string>
#include <string_view>

#include "fusion/core/error.hpp"

namespace fusion::rosbag2::internal {

class Cursor {
 public:
  Cursor(const std::uint8_t* data, std::size_t size, std::string what) : p_(data), end_(data + size), what_(std::move(what)) {}

  std::size_t left() const { return static_cast<std::size_t>(end_ - p_); }
  bool done() const { return p_ == end_; }
  const std::uint8_t* here() const { return p_; }
  const std::string& what() const { return what_; }

  void Need(std::uint64_t n, const char* field) const {
    if (n > left())
      throw InputError(what_ + ": " + field + " needs " + std::to_string(n) + " bytes but the record has " +
                       std::to_string(left()) + " left");
  }
  template <typename T>
  T Read(const char* field) {
    Need(sizeof(T), field);
    T v;
    std::memcpy(&v, p_, sizeof(T));  // x86-64 / aarch64: little endian, as MCAP
    p_ += sizeof(T);
    return v;
  }
  std::string_view Bytes(std::uint64_t n, const char* field) {
    Need(n, field);
    std::string_view v(reinterpret_cast<const char*>(p_), static_cast<std::size_t>(n));
    p_ += n;
    return v;
  }
  /// uint32 length + bytes.
  std::string String(const char* field) { return std::string(Bytes(Read<std::uint32_t>(field), field)); }
  /// uint32 byte length + that many bytes, as a sub-cursor.
  Cursor Sub32(const char* field) {
    const std::uint32_t n = Read<std::uint32_t>(field);
    const std::uint8_t* start = p_;
    Bytes(n, field);
    return Cursor(start, n, what_);
  }

 private:
  const std::uint8_t* p_;
  const std::uint8_t* end_;
  std::string what_;
};

inline void Put(std::string* out, const void* p, std::size_t n) { out->append(static_cast<const char*>(p), n); }
template <typename T>
void Put(std::string* out, T v) {
  Put(out, &v, sizeof(T));
}
inline void PutString(std::string* out, std::string_view s) {
  Put<std::uint32_t>(out, static_cast<std::uint32_t>(s.size()));
  out->append(s.data(), s.size());
}

std::uint32_t Crc32(std::uint32_t crc, const void* data, std::size_t size);

}  // namespace fusion::rosbag2::internal
