#include "fusion/rosbag2/cdr.hpp"

namespace fusion::rosbag2 {

namespace {
constexpr std::size_t kEncapsulationBytes = 4;
}

CdrReader::CdrReader(const std::uint8_t* data, std::size_t size, std::string where) : where_(std::move(where)) {
  if (size < kEncapsulationBytes) throw InputError(where_ + ": " + std::to_string(size) + " bytes: too short for CDR");
  if (data[0] != 0x00 || (data[1] != 0x00 && data[1] != 0x01))
    throw InputError(where_ + ": encapsulation " + std::to_string(data[0]) + "," + std::to_string(data[1]) +
                     " is not plain CDR (XCDR1, little or big endian)");
  swap_ = data[1] == 0x00;  // the hosts we build for are little endian
  p_ = data + kEncapsulationBytes;
  size_ = size - kEncapsulationBytes;
}

void CdrReader::Align(std::size_t a) {
  const std::size_t pad = (a - pos_ % a) % a;
  // Padding at the very end is tolerated only when a read follows (Need checks that).
  pos_ = std::min(size_, pos_ + pad);
}

void CdrReader::Need(std::size_t n) const {
  if (n > size_ - pos_)
    throw InputError(where_ + ": CDR data ends at byte " + std::to_string(size_ + kEncapsulationBytes) + ", " +
                     std::to_string(n) + " more bytes needed at byte " + std::to_string(pos_ + kEncapsulationBytes) +
                     " (the message is not the type its schema names)");
}

std::string CdrReader::ReadString() {
  const std::uint32_t n = Read<std::uint32_t>();
  if (n == 0) return std::string();  // some writers omit the NUL of an empty string
  Need(n);
  std::string s(reinterpret_cast<const char*>(p_ + pos_), n - 1);
  if (p_[pos_ + n - 1] != 0) throw InputError(where_ + ": a CDR string without its terminating NUL");
  pos_ += n;
  return s;
}

std::uint32_t CdrReader::ReadCount(std::size_t min_element_bytes) {
  const std::uint32_t n = Read<std::uint32_t>();
  if (min_element_bytes > 0 && n > left() / min_element_bytes)
    throw InputError(where_ + ": a sequence of " + std::to_string(n) + " elements in " + std::to_string(left()) +
                     " bytes (the message is not the type its schema names)");
  return n;
}

CdrWriter::CdrWriter() { buffer_.assign({'\0', '\1', '\0', '\0'}); }

void CdrWriter::Align(std::size_t a) {
  const std::size_t pos = buffer_.size() - kEncapsulationBytes;
  buffer_.append((a - pos % a) % a, '\0');
}

void CdrWriter::WriteString(const std::string& s) {
  Write<std::uint32_t>(static_cast<std::uint32_t>(s.size() + 1));
  buffer_.append(s);
  buffer_.push_back('\0');
}

void CdrWriter::WriteCount(std::size_t n) { Write<std::uint32_t>(static_cast<std::uint32_t>(n)); }

}  // namespace fusion::rosbag2
