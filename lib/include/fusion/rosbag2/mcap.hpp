#pragma once
// The MCAP container (https://mcap.dev/spec, format version 0), read and written without ROS.
//
// Reader: the file is mapped read-only; every length, count and size read from it is checked
// against the bytes that are there before anything is allocated or copied, so a damaged file is
// an Error (kInvalidInput) naming the file and the record's byte offset, never a crash or an
// unbounded allocation.
//  * With a summary section (footer -> summary start, CRC checked when non-zero) the chunks are
//    found through its chunk indexes; without one (a recording that was not closed) or with a
//    damaged one the data section is scanned record by record.
//  * A file cut short (no footer, a record running past the end) is read up to the last
//    complete record, and McapReader::warnings() says where it stopped (`ros2 bag reindex`
//    users expect the intact part).
//  * Chunks: compression "" (none), "zstd", "lz4" (LZ4 frame format); the uncompressed CRC-32 is
//    checked when the writer stored one (non-zero).
// Messages are listed at Open (every chunk decompressed once, CRCs checked) and handed out in
// log-time order (file order among equal times); a message's payload is decompressed again on
// demand, with the most recent chunks cached.
//
// Writer: chunked (one chunk per `chunk_size_bytes` of records), every chunk followed by its
// message indexes, then a summary (schemas, channels, statistics, chunk indexes), summary
// offsets and the footer with the summary CRC, as the official writers do. The writer writes
// where it is told: callers write to a temporary name and rename (nothing half-written).
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace fusion::rosbag2 {

struct McapSchema {
  std::uint16_t id = 0;
  std::string name;      ///< e.g. "sensor_msgs/msg/Image"
  std::string encoding;  ///< e.g. "ros2msg", "jsonschema"
  std::string data;      ///< the definition
  std::uint64_t record_offset = 0;  ///< byte offset of its record in the file (0: unknown)
};

struct McapChannel {
  std::uint16_t id = 0;
  std::uint16_t schema_id = 0;  ///< 0: no schema
  std::string topic;
  std::string message_encoding;  ///< e.g. "cdr", "json"
  std::map<std::string, std::string> metadata;
  std::uint64_t record_offset = 0;  ///< byte offset of its record in the file (0: inside a chunk)
  std::uint64_t chunk_offset = 0;   ///< the chunk's offset when the record is inside a chunk
};

/// Where one message is: in a chunk (its index in McapReader's chunk list and the byte offset of
/// its record in the uncompressed chunk) or loose in the data section (chunk = kLoose, offset =
/// the record's file offset).
struct McapMessageRef {
  static constexpr std::uint32_t kLoose = 0xffffffffu;
  std::uint64_t log_time = 0;
  std::uint64_t publish_time = 0;
  std::uint32_t sequence = 0;
  std::uint16_t channel_id = 0;
  std::uint32_t chunk = kLoose;
  std::uint64_t offset = 0;
};

class McapReader {
 public:
  /// Maps and indexes the file. Errors (kInvalidInput) name the file and the byte offset: not an
  /// MCAP file, a record that is not what its opcode says, a chunk whose CRC or compression is
  /// wrong, a message on an unknown channel.
  static std::unique_ptr<McapReader> Open(const std::filesystem::path& path);
  ~McapReader();
  McapReader(const McapReader&) = delete;
  McapReader& operator=(const McapReader&) = delete;

  const std::filesystem::path& path() const { return path_; }
  const std::string& profile() const { return profile_; }
  const std::map<std::uint16_t, McapSchema>& schemas() const { return schemas_; }
  const std::map<std::uint16_t, McapChannel>& channels() const { return channels_; }
  /// Every message, sorted by log time (stable: file order among equal times).
  const std::vector<McapMessageRef>& messages() const { return messages_; }
  /// True when the chunks were found through the summary's chunk indexes.
  bool used_summary() const { return used_summary_; }
  std::size_t chunk_count() const { return chunks_.size(); }
  /// Things that did not stop the reading (a truncated file, a damaged summary), one line each.
  const std::vector<std::string>& warnings() const { return warnings_; }

  /// The payload of a message (valid until the next call of Payload). Errors as Open.
  std::string_view Payload(const McapMessageRef& ref);
  /// "file: offset N" of a message's record (chunk records: the chunk's offset and the offset
  /// inside the uncompressed chunk), for error messages.
  std::string Where(const McapMessageRef& ref) const;

  struct Chunk {
    std::uint64_t offset = 0;  ///< of the chunk record in the file
    std::string compression;
    std::uint64_t uncompressed_size = 0;
    std::uint32_t uncompressed_crc = 0;
    std::uint64_t records_offset = 0, records_size = 0;  ///< compressed records in the file
  };
  /// The chunks in file order (McapMessageRef::chunk indexes them).
  const std::vector<Chunk>& chunks() const { return chunks_; }

 private:
  McapReader() = default;
  void ReadSummary(std::uint64_t summary_start, std::uint64_t summary_end);
  void ScanDataSection();
  void ParseChunkHeader(std::uint64_t offset, std::uint64_t length, Chunk* chunk) const;
  void IndexChunk(std::uint32_t index);
  const std::string& Decompressed(std::uint32_t index);
  std::string ChunkTopics(const Chunk& chunk, std::string_view records) const;
  std::string TopicsOfRaw(std::uint32_t index) const;
  std::string TopicOf(std::uint16_t channel) const;

  std::filesystem::path path_;
  const std::uint8_t* data_ = nullptr;
  std::size_t size_ = 0;
  std::string profile_;
  std::map<std::uint16_t, McapSchema> schemas_;
  std::map<std::uint16_t, McapChannel> channels_;
  std::vector<Chunk> chunks_;
  std::vector<McapMessageRef> messages_;
  std::vector<std::string> warnings_;
  bool used_summary_ = false;
  // A few decompressed chunks (most recent last).
  std::vector<std::pair<std::uint32_t, std::string>> cache_;
};

/// "at offset N" / "in the chunk record at offset N": where a channel's record is, for messages.
std::string ChannelWhere(const McapChannel& channel);

enum class McapCompression { kNone, kZstd, kLz4 };
/// "none" | "zstd" | "lz4"; nullopt otherwise.
std::optional<McapCompression> ParseMcapCompression(const std::string& name);

struct McapWriterOptions {
  McapCompression compression = McapCompression::kZstd;
  /// A chunk is closed once its uncompressed records reach this many bytes.
  std::size_t chunk_size_bytes = 4u << 20;
  std::string profile = "ros2";  ///< the header's profile ("ros2" for rosbag2 readers; "" for plain)
  std::string library = "fusion";
};

class McapWriter {
 public:
  /// Creates (truncates) `path`; Error (kInvalidInput) naming it when it cannot be written.
  McapWriter(const std::filesystem::path& path, const McapWriterOptions& options = {});
  ~McapWriter();
  McapWriter(const McapWriter&) = delete;
  McapWriter& operator=(const McapWriter&) = delete;

  /// Returns the new schema's id (1, 2, ...).
  std::uint16_t AddSchema(const std::string& name, const std::string& encoding, const std::string& data);
  /// Returns the new channel's id (0, 1, ...). schema_id 0 = no schema.
  std::uint16_t AddChannel(const std::string& topic, const std::string& message_encoding, std::uint16_t schema_id,
                           const std::map<std::string, std::string>& metadata = {});
  void Write(std::uint16_t channel_id, std::uint64_t log_time, std::uint64_t publish_time, std::string_view data);
  /// Flushes the last chunk, writes the summary and the footer and closes the file. Must be
  /// called for a complete file (the destructor only closes what was written).
  void Close();

 private:
  void FlushChunk();
  void WriteRecord(std::uint8_t opcode, const std::string& body);

  McapWriterOptions options_;
  std::filesystem::path path_;
  std::ofstream out_;
  std::uint64_t position_ = 0;
  std::uint32_t data_crc_ = 0;  // CRC-32 of everything written before the DataEnd record
  std::vector<std::string> schema_records_, channel_records_;
  std::map<std::uint16_t, std::uint16_t> channel_schema_;
  std::map<std::uint16_t, std::uint64_t> channel_counts_;
  std::uint16_t next_schema_ = 1, next_channel_ = 0;
  // The open chunk.
  std::string chunk_;
  std::uint64_t chunk_start_ = 0, chunk_end_ = 0;
  std::map<std::uint16_t, std::vector<std::pair<std::uint64_t, std::uint64_t>>> chunk_index_;  // channel -> (time, offset)
  std::vector<std::string> chunk_index_records_;
  std::uint64_t message_count_ = 0, start_time_ = 0, end_time_ = 0;
  std::uint32_t chunk_count_ = 0;
  bool closed_ = false;
};

}  // namespace fusion::rosbag2
