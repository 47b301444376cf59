#pragma once
// ROS 2's CDR encoding (OMG XCDR1, as rmw_fastrtps / rmw_cyclonedds serialize and rosbag2
// stores): a 4-byte encapsulation header (0x00 0x01 = little endian CDR; 0x00 0x00 = big endian)
// then the fields, each primitive aligned to its own size (at most 8) counted from the end of the
// header; strings are a uint32 length that counts the terminating NUL, the bytes and the NUL;
// sequences a uint32 count then the elements; fixed arrays just the elements.
//
// CdrReader checks every count and length against the bytes that are left before it allocates
// (a count of elements needs at least that many bytes times the element's size) and throws an
// Error (kInvalidInput) naming `where` when the data runs out or is not CDR.
#include <cstdint>
#include <cstring>
#include <string>
#include <type_traits>
#include <vector>

#include "fusion/core/error.hpp"

namespace fusion::rosbag2 {

class CdrReader {
 public:
  CdrReader(const std::uint8_t* data, std::size_t size, std::string where);

  template <typename T>
  T Read() {
    static_assert(std::is_arithmetic_v<T>);
    Align(sizeof(T));
    Need(sizeof(T));
    T v;
    std::memcpy(&v, p_ + pos_, sizeof(T));
    if (swap_) v = Swapped(v);
    pos_ += sizeof(T);
    return v;
  }
  std::string ReadString();
  /// A sequence's element count, checked against the bytes left (each element needs at least
  /// `min_element_bytes`).
  std::uint32_t ReadCount(std::size_t min_element_bytes);
  /// `n` primitives in a row (a fixed array or a sequence's elements).
  template <typename T>
  void ReadArray(T* out, std::size_t n) {
    static_assert(std::is_arithmetic_v<T>);
    if (n == 0) return;
    Align(sizeof(T));
    Need(n * sizeof(T));
    std::memcpy(out, p_ + pos_, n * sizeof(T));
    if (swap_)
      for (std::size_t i = 0; i < n; ++i) out[i] = Swapped(out[i]);
    pos_ += n * sizeof(T);
  }
  std::size_t left() const { return size_ - pos_; }
  const std::string& where() const { return where_; }

 private:
  void Align(std::size_t a);
  void Need(std::size_t n) const;
  template <typename T>
  static T Swapped(T v) {
    unsigned char b[sizeof(T)];
    std::memcpy(b, &v, sizeof(T));
    for (std::size_t i = 0; i < sizeof(T) / 2; ++i) std::swap(b[i], b[sizeof(T) - 1 - i]);
    std::memcpy(&v, b, sizeof(T));
    return v;
  }

  const std::uint8_t* p_;  // the fields (after the encapsulation header)
  std::size_t size_;
  std::size_t pos_ = 0;
  bool swap_ = false;
  std::string where_;
};

/// Writes little-endian CDR (the encapsulation header first).
class CdrWriter {
 public:
  CdrWriter();
  template <typename T>
  void Write(T v) {
    static_assert(std::is_arithmetic_v<T>);
    Align(sizeof(T));
    const std::size_t at = buffer_.size();
    buffer_.resize(at + sizeof(T));
    std::memcpy(&buffer_[at], &v, sizeof(T));
  }
  void WriteString(const std::string& s);
  void WriteCount(std::size_t n);
  template <typename T>
  void WriteArray(const T* data, std::size_t n) {
    static_assert(std::is_arithmetic_v<T>);
    if (n == 0) return;
    Align(sizeof(T));
    const std::size_t at = buffer_.size();
    buffer_.resize(at + n * sizeof(T));
    std::memcpy(&buffer_[at], data, n * sizeof(T));
  }
  const std::string& buffer() const { return buffer_; }
  std::string Take() { return std::move(buffer_); }

 private:
  void Align(std::size_t a);
  std::string buffer_;
};

}  // namespace fusion::rosbag2
