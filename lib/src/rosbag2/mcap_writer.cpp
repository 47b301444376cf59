#include <lz4frame.h>
#include <zstd.h>

#include "fusion/core/error.hpp"
#include "fusion/rosbag2/mcap.hpp"
#include "rosbag2/bytes.hpp"
#include "rosbag2/mcap_internal.hpp"

namespace fs = std::filesystem;

namespace fusion::rosbag2 {

using internal::Put;
using internal::PutString;

namespace {
// zstd level 1: the depth images dominate and compress nearly as well as at the default level 3
// (rosbag2's "fast" preset is level 1 too).
constexpr int kZstdLevel = 1;
constexpr std::uint64_t kMessageHeader = 2 + 4 + 8 + 8;
}  // namespace

std::optional<McapCompression> ParseMcapCompression(const std::string& name) {
  if (name == "none") return McapCompression::kNone;
  if (name == "zstd") return McapCompression::kZstd;
  if (name == "lz4") return McapCompression::kLz4;
  return std::nullopt;
}

McapWriter::McapWriter(const fs::path& path, const McapWriterOptions& options) : options_(options), path_(path) {
  FUSION_CHECK(options.chunk_size_bytes > 0, "McapWriterOptions::chunk_size_bytes must be positive");
  out_.open(path, std::ios::binary | std::ios::trunc);
  if (!out_) throw InputError(path.string() + ": cannot write the file");
  out_.write(reinterpret_cast<const char*>(kMcapMagic), kMcapMagicSize);
  data_crc_ = internal::Crc32(0, kMcapMagic, kMcapMagicSize);
  position_ = kMcapMagicSize;
  std::string header;
  PutString(&header, options_.profile);
  PutString(&header, options_.library);
  WriteRecord(kOpHeader, header);
}

McapWriter::~McapWriter() = default;

void McapWriter::WriteRecord(std::uint8_t opcode, const std::string& body) {
  std::string prefix;
  Put<std::uint8_t>(&prefix, opcode);
  Put<std::uint64_t>(&prefix, body.size());
  out_.write(prefix.data(), static_cast<std::streamsize>(prefix.size()));
  out_.write(body.data(), static_cast<std::streamsize>(body.size()));
  data_crc_ = internal::Crc32(data_crc_, prefix.data(), prefix.size());
  data_crc_ = internal::Crc32(data_crc_, body.data(), body.size());
  position_ += prefix.size() + body.size();
  if (!out_) throw InputError(path_.string() + ": writing failed (disk full?)");
}

std::uint16_t McapWriter::AddSchema(const std::string& name, const std::string& encoding, const std::string& data) {
  FUSION_CHECK(!closed_, "McapWriter::AddSchema after Close");
  const std::uint16_t id = next_schema_++;
  std::string body;
  Put<std::uint16_t>(&body, id);
  PutString(&body, name);
  PutString(&body, encoding);
  PutString(&body, data);
  WriteRecord(kOpSchema, body);
  schema_records_.push_back(body);
  return id;
}

std::uint16_t McapWriter::AddChannel(const std::string& topic, const std::string& message_encoding,
                                     std::uint16_t schema_id, const std::map<std::string, std::string>& metadata) {
  FUSION_CHECK(!closed_, "McapWriter::AddChannel after Close");
  FUSION_CHECK(schema_id < next_schema_, "McapWriter::AddChannel: unknown schema");
  const std::uint16_t id = next_channel_++;
  std::string body, meta;
  Put<std::uint16_t>(&body, id);
  Put<std::uint16_t>(&body, schema_id);
  PutString(&body, topic);
  PutString(&body, message_encoding);
  for (const auto& [k, v] : metadata) {
    PutString(&meta, k);
    PutString(&meta, v);
  }
  PutString(&body, meta);
  WriteRecord(kOpChannel, body);
  channel_records_.push_back(body);
  channel_schema_[id] = schema_id;
  channel_counts_[id] = 0;
  return id;
}

void McapWriter::Write(std::uint16_t channel_id, std::uint64_t log_time, std::uint64_t publish_time, std::string_view data) {
  FUSION_CHECK(!closed_, "McapWriter::Write after Close");
  FUSION_CHECK(channel_schema_.count(channel_id), "McapWriter::Write: unknown channel");
  if (chunk_.empty()) {
    chunk_start_ = log_time;
    chunk_end_ = log_time;
  }
  chunk_start_ = std::min(chunk_start_, log_time);
  chunk_end_ = std::max(chunk_end_, log_time);
  chunk_index_[channel_id].emplace_back(log_time, chunk_.size());
  const std::uint32_t sequence = static_cast<std::uint32_t>(channel_counts_[channel_id]++);
  Put<std::uint8_t>(&chunk_, kOpMessage);
  Put<std::uint64_t>(&chunk_, kMessageHeader + data.size());
  Put<std::uint16_t>(&chunk_, channel_id);
  Put<std::uint32_t>(&chunk_, sequence);
  Put<std::uint64_t>(&chunk_, log_time);
  Put<std::uint64_t>(&chunk_, publish_time);
  chunk_.append(data.data(), data.size());
  if (message_count_ == 0) start_time_ = end_time_ = log_time;
  start_time_ = std::min(start_time_, log_time);
  end_time_ = std::max(end_time_, log_time);
  ++message_count_;
  if (chunk_.size() >= options_.chunk_size_bytes) FlushChunk();
}

void McapWriter::FlushChunk() {
  if (chunk_.empty()) return;
  std::string compressed;
  std::string compression;
  switch (options_.compression) {
    case McapCompression::kNone: break;
    case McapCompression::kZstd: {
      compression = "zstd";
      compressed.resize(ZSTD_compressBound(chunk_.size()));
      const std::size_t n = ZSTD_compress(compressed.data(), compressed.size(), chunk_.data(), chunk_.size(), kZstdLevel);
      FUSION_CHECK(!ZSTD_isError(n), "zstd compression failed");
      compressed.resize(n);
      break;
    }
    case McapCompression::kLz4: {
      compression = "lz4";
      LZ4F_preferences_t prefs{};
      prefs.frameInfo.contentSize = chunk_.size();
      compressed.resize(LZ4F_compressFrameBound(chunk_.size(), &prefs));
      const std::size_t n = LZ4F_compressFrame(compressed.data(), compressed.size(), chunk_.data(), chunk_.size(), &prefs);
      FUSION_CHECK(!LZ4F_isError(n), "lz4 compression failed");
      compressed.resize(n);
      break;
    }
  }
  const std::string& records = options_.compression == McapCompression::kNone ? chunk_ : compressed;
  std::string body;
  Put<std::uint64_t>(&body, chunk_start_);
  Put<std::uint64_t>(&body, chunk_end_);
  Put<std::uint64_t>(&body, chunk_.size());
  Put<std::uint32_t>(&body, internal::Crc32(0, chunk_.data(), chunk_.size()));
  PutString(&body, compression);
  Put<std::uint64_t>(&body, records.size());
  body += records;
  const std::uint64_t chunk_offset = position_;
  WriteRecord(kOpChunk, body);
  const std::uint64_t chunk_length = position_ - chunk_offset;

  // Message indexes, one per channel of the chunk.
  const std::uint64_t index_start = position_;
  std::string offsets;
  for (const auto& [channel, entries] : chunk_index_) {
    Put<std::uint16_t>(&offsets, channel);
    Put<std::uint64_t>(&offsets, position_);
    std::string idx, list;
    Put<std::uint16_t>(&idx, channel);
    for (const auto& [t, off] : entries) {
      Put<std::uint64_t>(&list, t);
      Put<std::uint64_t>(&list, off);
    }
    PutString(&idx, list);
    WriteRecord(kOpMessageIndex, idx);
  }
  std::string ci;
  Put<std::uint64_t>(&ci, chunk_start_);
  Put<std::uint64_t>(&ci, chunk_end_);
  Put<std::uint64_t>(&ci, chunk_offset);
  Put<std::uint64_t>(&ci, chunk_length);
  PutString(&ci, offsets);
  Put<std::uint64_t>(&ci, position_ - index_start);
  PutString(&ci, compression);
  Put<std::uint64_t>(&ci, records.size());
  Put<std::uint64_t>(&ci, chunk_.size());
  chunk_index_records_.push_back(ci);
  ++chunk_count_;
  chunk_.clear();
  chunk_index_.clear();
}

void McapWriter::Close() {
  if (closed_) return;
  FlushChunk();
  std::string data_end;
  Put<std::uint32_t>(&data_end, data_crc_);
  WriteRecord(kOpDataEnd, data_end);

  // Summary: groups of schemas, channels, statistics, chunk indexes; then their offsets.
  const std::uint64_t summary_start = position_;
  data_crc_ = 0;  // from here on: the summary CRC
  struct Group {
    std::uint8_t opcode;
    std::uint64_t start, length;
  };
  std::vector<Group> groups;
  auto write_group = [&](std::uint8_t opcode, const std::vector<std::string>& bodies) {
    if (bodies.empty()) return;
    const std::uint64_t start = position_;
    for (const auto& b : bodies) WriteRecord(opcode, b);
    groups.push_back({opcode, start, position_ - start});
  };
  write_group(kOpSchema, schema_records_);
  write_group(kOpChannel, channel_records_);
  std::string stats, counts;
  Put<std::uint64_t>(&stats, message_count_);
  Put<std::uint16_t>(&stats, static_cast<std::uint16_t>(schema_records_.size()));
  Put<std::uint32_t>(&stats, static_cast<std::uint32_t>(channel_records_.size()));
  Put<std::uint32_t>(&stats, 0);  // attachments
  Put<std::uint32_t>(&stats, 0);  // metadata
  Put<std::uint32_t>(&stats, chunk_count_);
  Put<std::uint64_t>(&stats, start_time_);
  Put<std::uint64_t>(&stats, end_time_);
  for (const auto& [channel, n] : channel_counts_) {
    Put<std::uint16_t>(&counts, channel);
    Put<std::uint64_t>(&counts, n);
  }
  PutString(&stats, counts);
  write_group(kOpStatistics, {stats});
  write_group(kOpChunkIndex, chunk_index_records_);
  const std::uint64_t summary_offset_start = position_;
  for (const Group& g : groups) {
    std::string so;
    Put<std::uint8_t>(&so, g.opcode);
    Put<std::uint64_t>(&so, g.start);
    Put<std::uint64_t>(&so, g.length);
    WriteRecord(kOpSummaryOffset, so);
  }
  std::string footer_prefix, footer;
  Put<std::uint8_t>(&footer_prefix, kOpFooter);
  Put<std::uint64_t>(&footer_prefix, 20);
  Put<std::uint64_t>(&footer, summary_start);
  Put<std::uint64_t>(&footer, summary_offset_start);
  std::uint32_t crc = internal::Crc32(data_crc_, footer_prefix.data(), footer_prefix.size());
  crc = internal::Crc32(crc, footer.data(), footer.size());
  Put<std::uint32_t>(&footer, crc);
  out_.write(footer_prefix.data(), static_cast<std::streamsize>(footer_prefix.size()));
  out_.write(footer.data(), static_cast<std::streamsize>(footer.size()));
  out_.write(reinterpret_cast<const char*>(kMcapMagic), kMcapMagicSize);
  out_.close();
  if (!out_) throw InputError(path_.string() + ": writing failed (disk full?)");
  closed_ = true;
}

}  // namespace fusion::rosbag2
