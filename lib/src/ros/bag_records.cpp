// The record structure of a ROS 1 bag (format 2.0, http://wiki.ros.org/Bags/Format/2.0) walked
// before rosbag opens it. rosbag trusts every length and count in the file: a record whose
// header or data length says 0xFFFFFFFF makes it allocate 4 GiB before reading a byte of it, and
// under a memory cap its Buffer asserts and the process aborts. Here each length and count is
// checked against the bytes the file (or the chunk) has, reading the record headers only.
//
// The format: "#ROSBAG V2.0\n", then records <header_len u32><header><data_len u32><data>; a
// header is fields <field_len u32><name>=<value>, one of them op (u8). The ops checked:
//   0x03 bag header   index_pos u64 (0: unindexed), conn_count u32, chunk_count u32
//   0x05 chunk        compression ("none", "bz2", "lz4"), size u32 (uncompressed); data: records
//   0x04 index data   ver u32, conn u32, count u32; data: count x (time u64, offset u32)
//   0x06 chunk info   ver u32, chunk_pos u64, start/end time, count u32; data: count x (conn u32, count u32)
//   0x07 connection, 0x02 message data: lengths only.
#include <algorithm>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "fusion/core/error.hpp"
#include "ros/bag_internal.hpp"
#include "rosbag2/bytes.hpp"

namespace fs = std::filesystem;

namespace fusion::ros::internal {
namespace {

constexpr char kMagic[] = "#ROSBAG V2.0\n";
constexpr std::uint64_t kMagicBytes = sizeof(kMagic) - 1;
constexpr std::uint8_t kOpMessage = 0x02, kOpBagHeader = 0x03, kOpIndexData = 0x04, kOpChunk = 0x05,
                       kOpChunkInfo = 0x06, kOpConnection = 0x07;
constexpr std::uint64_t kIndexEntryBytes = 12;     // time u64 + offset u32
constexpr std::uint64_t kChunkInfoEntryBytes = 8;  // conn u32 + count u32
// LZ4 cannot expand its input by more than about 255 times; bz2 far more, so a compressed
// chunk's claimed size is bounded by this absolute cap too.
constexpr std::uint64_t kLz4MaxRatio = 256;
constexpr std::uint64_t kMaxChunkBytes = 1ull << 30;  // 1 GiB uncompressed

struct Record {
  std::uint64_t pos = 0;  // offset of header_len
  std::uint8_t op = 0;
  std::map<std::string, std::string> fields;
  std::uint64_t data_pos = 0, data_len = 0;
  std::uint64_t end() const { return data_pos + data_len; }
};

// Reads records from bytes [begin, end) of a source: the file, or an uncompressed chunk's data.
class RecordReader {
 public:
  RecordReader(std::ifstream* file, std::string where) : file_(file), where_(std::move(where)) {}
  const std::string& where() const { return where_; }

  // The record at pos, which must lie within [pos, end); its data is not read.
  Record Read(std::uint64_t pos, std::uint64_t end, const std::string& within) {
    Record r;
    r.pos = pos;
    const std::uint32_t header_len = U32At(pos, end, "header length", within);
    if (header_len > end - pos - 4)
      Fail(pos, "its header length " + std::to_string(header_len) + " runs past the end of " + within);
    std::string header(header_len, '\0');
    ReadAt(pos + 4, header.data(), header_len);
    rosbag2::internal::Cursor c(reinterpret_cast<const std::uint8_t*>(header.data()), header.size(),
                                where_ + ": the record at byte " + std::to_string(pos));
    while (!c.done()) {
      const std::string field = c.String("header field");
      const auto eq = field.find('=');
      if (eq == std::string::npos) Fail(pos, "a header field has no '='");
      r.fields[field.substr(0, eq)] = field.substr(eq + 1);
    }
    const auto op = r.fields.find("op");
    if (op == r.fields.end() || op->second.size() != 1) Fail(pos, "its header has no one-byte op field");
    r.op = static_cast<std::uint8_t>(op->second[0]);
    const std::uint64_t data_len_pos = pos + 4 + header_len;
    const std::uint32_t data_len = U32At(data_len_pos, end, "data length", within);
    r.data_pos = data_len_pos + 4;
    r.data_len = data_len;
    if (data_len > end - r.data_pos)
      Fail(pos, "its data length " + std::to_string(data_len) + " runs past the end of " + within);
    return r;
  }

  template <typename T>
  T Field(const Record& r, const char* name) {
    const auto it = r.fields.find(name);
    if (it == r.fields.end() || it->second.size() != sizeof(T))
      Fail(r.pos, std::string("its header has no ") + std::to_string(sizeof(T)) + "-byte " + name + " field");
    T v;
    std::memcpy(&v, it->second.data(), sizeof(T));
    return v;
  }

  // The record's count field, which must fill its data with entries of entry_bytes exactly.
  std::uint32_t Count(const Record& r, std::uint64_t entry_bytes, const char* record, const char* entries) {
    const auto count = Field<std::uint32_t>(r, "count");
    if (count * entry_bytes != r.data_len)
      Fail(r.pos, std::string(record) + " of " + std::to_string(count) + " " + entries + " needs " +
                      std::to_string(count * entry_bytes) + " bytes, its data has " +
                      std::to_string(r.data_len));
    return count;
  }

  std::uint32_t U32At(std::uint64_t pos, std::uint64_t end, const char* what, const std::string& within) {
    if (end - pos < 4) Fail(pos, std::string("its ") + what + " runs past the end of " + within);
    std::uint32_t v;
    ReadAt(pos, &v, 4);
    return v;
  }

  void ReadAt(std::uint64_t pos, void* out, std::uint64_t n) {
    file_->seekg(static_cast<std::streamoff>(pos));
    file_->read(static_cast<char*>(out), static_cast<std::streamsize>(n));
    if (!*file_)
      throw InputError(where_ + ": cannot read " + std::to_string(n) + " bytes at byte " +
                       std::to_string(pos));
  }

  [[noreturn]] void Fail(std::uint64_t pos, const std::string& why) const {
    throw InputError(where_ + ": not a readable ROS 1 bag: the record at byte " + std::to_string(pos) + ": " +
                     why);
  }

 private:
  std::ifstream* file_;
  std::string where_;
};

}  // namespace

void CheckRos1BagRecords(const fs::path& path) {
  std::error_code ec;
  const std::uint64_t size = fs::file_size(path, ec);
  if (ec) return;  // rosbag reports what is wrong with the file
  std::ifstream file(path, std::ios::binary);
  char magic[kMagicBytes] = {};
  if (!file.read(magic, kMagicBytes) || std::memcmp(magic, kMagic, kMagicBytes) != 0)
    return;  // rosbag says which version
  RecordReader reader(&file, path.string());
  const std::string kFile = "the file (" + std::to_string(size) + " bytes)";

  const Record bag_header = reader.Read(kMagicBytes, size, kFile);
  if (bag_header.op != kOpBagHeader) reader.Fail(bag_header.pos, "the first record is not the bag header");
  const auto index_pos = reader.Field<std::uint64_t>(bag_header, "index_pos");
  const auto conn_count = reader.Field<std::uint32_t>(bag_header, "conn_count");
  const auto chunk_count = reader.Field<std::uint32_t>(bag_header, "chunk_count");
  // Unindexed (index_pos 0) or cut before its index: rosbag reads no further than the header and
  // says so (with what `rosbag reindex` would do).
  if (index_pos == 0 || index_pos >= size) return;

  std::set<std::uint64_t> chunks;       // positions of the chunk records
  std::set<std::uint64_t> chunk_infos;  // chunk_pos of each chunk info record
  std::uint64_t connections_in_index = 0;
  // The messages of the current chunk: offsets of its message records (uncompressed chunks) or
  // its uncompressed size (compressed ones), for the index data records that follow it.
  std::set<std::uint64_t> message_offsets;
  bool compressed = false;
  std::uint64_t uncompressed_size = 0;
  bool index_pos_is_a_record = false;  // rosbag parses a record header at index_pos
  for (std::uint64_t pos = bag_header.end(); pos < size;) {
    const Record r = reader.Read(pos, size, kFile);
    if (r.pos == index_pos) index_pos_is_a_record = true;
    if (r.op == kOpChunk) {
      chunks.insert(r.pos);
      const std::string compression = r.fields.count("compression") ? r.fields.at("compression") : "";
      const auto uncompressed = reader.Field<std::uint32_t>(r, "size");
      message_offsets.clear();
      compressed = false;
      if (compression == "none") {
        if (uncompressed != r.data_len)
          reader.Fail(r.pos, "an uncompressed chunk of " + std::to_string(r.data_len) +
                                 " bytes says its size is " + std::to_string(uncompressed));
        const std::string kChunk =
            "its chunk (at byte " + std::to_string(r.pos) + ", " + std::to_string(r.data_len) + " bytes)";
        for (std::uint64_t p = r.data_pos; p < r.end();) {
          const Record inner = reader.Read(p, r.end(), kChunk);
          if (inner.op == kOpMessage) message_offsets.insert(p - r.data_pos);
          p = inner.end();
        }
      } else {
        const std::uint64_t bound = compression == "lz4"
                                        ? std::min(kMaxChunkBytes, kLz4MaxRatio * r.data_len + 65536)
                                        : kMaxChunkBytes;
        if (uncompressed > bound)
          reader.Fail(r.pos, "a " + compression + " chunk of " + std::to_string(r.data_len) +
                                 " bytes claims " + std::to_string(uncompressed) + " uncompressed (at most " +
                                 std::to_string(bound) + ")");
        compressed = true;
        uncompressed_size = uncompressed;
      }
    } else if (r.op == kOpIndexData) {
      const std::uint32_t count = reader.Count(r, kIndexEntryBytes, "index data", "entries");
      if (chunks.empty()) reader.Fail(r.pos, "index data before any chunk");
      for (std::uint32_t i = 0; i < count; ++i) {
        std::uint32_t offset;
        reader.ReadAt(r.data_pos + i * kIndexEntryBytes + 8, &offset, 4);
        const bool ok = compressed ? offset < uncompressed_size : message_offsets.count(offset) > 0;
        if (!ok)
          reader.Fail(r.pos, "index entry " + std::to_string(i) + " points to byte " +
                                 std::to_string(offset) + " of its chunk, where no message record starts");
      }
    } else if (r.op == kOpChunkInfo) {
      reader.Count(r, kChunkInfoEntryBytes, "chunk info", "connections");
      const auto chunk_pos = reader.Field<std::uint64_t>(r, "chunk_pos");
      if (!chunks.count(chunk_pos))
        reader.Fail(r.pos,
                    "chunk info points to byte " + std::to_string(chunk_pos) + ", where no chunk starts");
      chunk_infos.insert(chunk_pos);
    } else if (r.op == kOpConnection) {
      // Its data is a header too (topic, type, md5sum, message_definition), which rosbag parses
      // trusting every field's length.
      constexpr std::uint32_t kMaxConnectionBytes = 16u << 20;  // a message definition is a few kB
      if (r.data_len > kMaxConnectionBytes)
        reader.Fail(r.pos,
                    "a connection record of " + std::to_string(r.data_len) + " bytes (at most 16 MiB)");
      std::string data(r.data_len, '\0');
      reader.ReadAt(r.data_pos, data.data(), r.data_len);
      rosbag2::internal::Cursor c(
          reinterpret_cast<const std::uint8_t*>(data.data()), data.size(),
          reader.where() + ": the connection record at byte " + std::to_string(r.pos));
      while (!c.done())
        if (c.String("connection header field").find('=') == std::string::npos)
          reader.Fail(r.pos, "a connection header field has no '='");
      if (r.pos >= index_pos) ++connections_in_index;
    }
    pos = r.end();
  }
  if (!index_pos_is_a_record)
    reader.Fail(bag_header.pos,
                "the bag header's index_pos " + std::to_string(index_pos) + " is not the start of a record");
  // rosbag reads conn_count connection records and chunk_count chunk infos from index_pos on.
  if (conn_count > connections_in_index || chunk_count > chunk_infos.size())
    reader.Fail(bag_header.pos, "the bag header counts " + std::to_string(conn_count) + " connections and " +
                                    std::to_string(chunk_count) + " chunks, its index has " +
                                    std::to_string(connections_in_index) + " and " +
                                    std::to_string(chunk_infos.size()));
}

}  // namespace fusion::ros::internal
