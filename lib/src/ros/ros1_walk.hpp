#pragma once
// A ROS 1 message's serialised bytes checked against its type before rosbag deserialises it:
// roscpp sizes every string and vector from the count in front of it, before it reads a byte of
// the elements, so a count of 0xFFFFFFFF in a corrupt bag allocates gigabytes (issue 20). The
// walk reads each count and requires the bytes it needs (at least one per element, the element
// size for numbers) to be there, without allocating; the field lists are those of ros2_cdr.hpp
// (Visit), with ROS 1's Header (seq, stamp, frame_id). ROS 1 serialisation: little endian, no
// padding, a uint32 count before each string and vector.
#include <ros/serialization.h>

#include <cstdint>
#include <cstring>
#include <string>
#include <type_traits>
#include <vector>

#include "fusion/core/error.hpp"
#include "ros/ros2_cdr.hpp"

namespace fusion::ros::internal {

class Ros1Walk {
 public:
  Ros1Walk(const std::uint8_t* data, std::size_t size, std::string where)
      : data_(data), size_(size), where_(std::move(where)) {}
  template <typename T>
  std::enable_if_t<std::is_arithmetic_v<T>> operator()(T&) { Skip(sizeof(T)); }
  void operator()(std::string&) { Skip(Count(1, "a string")); }
  template <typename T, std::size_t N>
  void operator()(boost::array<T, N>& a) {
    if constexpr (std::is_arithmetic_v<T>) {
      Skip(N * sizeof(T));
    } else {
      for (auto& e : a) Visit(*this, e);
    }
  }
  template <typename T>
  void operator()(std::vector<T>&) {
    if constexpr (std::is_arithmetic_v<T>) {
      Skip(static_cast<std::size_t>(Count(sizeof(T), "an array")) * sizeof(T));
    } else {
      const std::uint32_t n = Count(1, "an array");
      T element;
      for (std::uint32_t i = 0; i < n; ++i) Visit(*this, element);
    }
  }
  void Time(::ros::Time&) { Skip(8); }
  void Seq() { Skip(4); }
  /// The message must end where its bytes do (trailing bytes are another type's).
  void Finish() const {
    if (pos_ != size_)
      throw InputError(where_ + ": " + std::to_string(size_ - pos_) + " bytes after the message's last field");
  }

 private:
  std::uint32_t Count(std::size_t min_element_bytes, const char* what) {
    Need(4);
    std::uint32_t n;
    std::memcpy(&n, data_ + pos_, 4);  // ROS 1 is little endian, as every host ROS 1 runs on
    pos_ += 4;
    if (n > (size_ - pos_) / min_element_bytes)
      throw InputError(where_ + ": " + what + " of " + std::to_string(n) + " elements at byte " +
                       std::to_string(pos_ - 4) + " in a message of " + std::to_string(size_) +
                       " bytes (corrupt length)");
    return n;
  }
  void Need(std::size_t n) const {
    if (n > size_ - pos_)
      throw InputError(where_ + ": the message ends inside a field (byte " + std::to_string(pos_) + " of " +
                       std::to_string(size_) + ")");
  }
  void Skip(std::size_t n) {
    Need(n);
    pos_ += n;
  }
  const std::uint8_t* data_;
  std::size_t size_, pos_ = 0;
  std::string where_;
};

// ROS 1's Header has the seq that ROS 2's lacks (found by argument-dependent lookup from the
// field lists' templates; a better match than their Header overload).
inline void Visit(Ros1Walk& a, std_msgs::Header& m) {
  a.Seq();
  a.Time(m.stamp);
  a(m.frame_id);
}

/// Throws InputError (naming `where`) unless `bytes` are a well-formed serialised M.
template <class M>
void CheckRos1Message(const std::vector<std::uint8_t>& bytes, const std::string& where) {
  Ros1Walk walk(bytes.data(), bytes.size(), where);
  M shape;  // the field list's types only: nothing is read into it
  Visit(walk, shape);
  walk.Finish();
}

}  // namespace fusion::ros::internal
