#pragma once
// MCAP's magic bytes and record opcodes (https://mcap.dev/spec).
#include <cstddef>
#include <cstdint>

namespace fusion::rosbag2 {

inline constexpr std::uint8_t kMcapMagic[] = {0x89, 'M', 'C', 'A', 'P', 0x30, '\r', '\n'};
inline constexpr std::size_t kMcapMagicSize = sizeof kMcapMagic;

enum : std::uint8_t {
  kOpHeader = 0x01,
  kOpFooter = 0x02,
  kOpSchema = 0x03,
  kOpChannel = 0x04,
  kOpMessage = 0x05,
  kOpChunk = 0x06,
  kOpMessageIndex = 0x07,
  kOpChunkIndex = 0x08,
  kOpAttachment = 0x09,
  kOpAttachmentIndex = 0x0A,
  kOpStatistics = 0x0B,
  kOpMetadata = 0x0C,
  kOpMetadataIndex = 0x0D,
  kOpSummaryOffset = 0x0E,
  kOpDataEnd = 0x0F,
};

}  // namespace fusion::rosbag2
