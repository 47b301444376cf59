#include <fcntl.h>
#include <libdeflate.h>
#include <lz4frame.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>
#define ZSTD_STATIC_LINKING_ONLY  // ZSTD_decompressBound: a bound from the frame headers
#include <zstd.h>

#include <algorithm>
#include <set>

#include "fusion/rosbag2/mcap.hpp"
#include "rosbag2/bytes.hpp"
#include "rosbag2/mcap_internal.hpp"

namespace fs = std::filesystem;

namespace fusion::rosbag2 {

namespace internal {
std::uint32_t Crc32(std::uint32_t crc, const void* data, std::size_t size) {
  return libdeflate_crc32(crc, data, size);
}
}  // namespace internal

using internal::Cursor;

namespace {

// LZ4's densest encoding spends one byte per 255 bytes of match length, so a frame of n bytes
// cannot hold more than ~255 n bytes; the margin covers the frame and block headers.
constexpr std::uint64_t kLz4MaxRatio = 256;
constexpr std::uint64_t kLz4MarginBytes = 1024;
constexpr std::size_t kChunkCacheSize = 4;
constexpr std::size_t kRecordPrefix = 9;  // opcode + uint64 length
constexpr std::size_t kFooterBody = 20;

std::string Hex(std::uint32_t v) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "0x%08x", v);
  return buf;
}

}  // namespace

std::unique_ptr<McapReader> McapReader::Open(const fs::path& path) {
  std::unique_ptr<McapReader> r(new McapReader());
  r->path_ = path;
  const std::string p = path.string();
  const int fd = ::open(p.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throw InputError(p + ": cannot open the file");
  struct stat st {};
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    ::close(fd);
    throw InputError(p + ": not a regular file");
  }
  r->size_ = static_cast<std::size_t>(st.st_size);
  if (r->size_ > 0) {
    void* m = ::mmap(nullptr, r->size_, PROT_READ, MAP_PRIVATE, fd, 0);
    if (m == MAP_FAILED) {
      ::close(fd);
      throw InputError(p + ": cannot map the file");
    }
    r->data_ = static_cast<const std::uint8_t*>(m);
  }
  ::close(fd);

  if (r->size_ < kMcapMagicSize || std::memcmp(r->data_, kMcapMagic, kMcapMagicSize) != 0)
    throw InputError(p + ": offset 0: not an MCAP file (it does not start with MCAP's magic bytes)");
  // Header record.
  if (r->size_ >= kMcapMagicSize + kRecordPrefix && r->data_[kMcapMagicSize] == kOpHeader) {
    Cursor c(r->data_ + kMcapMagicSize, r->size_ - kMcapMagicSize, p + ": header record at offset 8");
    c.Read<std::uint8_t>("opcode");
    const auto len = c.Read<std::uint64_t>("length");
    Cursor body(c.here(), static_cast<std::size_t>(std::min<std::uint64_t>(len, c.left())), c.what());
    c.Need(len, "header");
    r->profile_ = body.String("profile");
  } else {
    throw InputError(p + ": offset 8: not an MCAP file (no header record after the magic bytes)");
  }

  // The summary, when the file ends with a footer that points to one.
  bool indexed = false;
  const std::size_t footer_size = kRecordPrefix + kFooterBody;
  if (r->size_ >= 2 * kMcapMagicSize + footer_size &&
      std::memcmp(r->data_ + r->size_ - kMcapMagicSize, kMcapMagic, kMcapMagicSize) == 0) {
    const std::size_t fp = r->size_ - kMcapMagicSize - footer_size;
    Cursor f(r->data_ + fp, footer_size, p + ": footer record at offset " + std::to_string(fp));
    const auto op = f.Read<std::uint8_t>("opcode");
    const auto len = f.Read<std::uint64_t>("length");
    if (op == kOpFooter && len == kFooterBody) {
      const auto summary_start = f.Read<std::uint64_t>("summary_start");
      const auto summary_offset_start = f.Read<std::uint64_t>("summary_offset_start");
      const auto summary_crc = f.Read<std::uint32_t>("summary_crc");
      if (summary_start != 0) {
        const std::uint64_t end =
            summary_offset_start != 0 && summary_offset_start >= summary_start && summary_offset_start <= fp
                ? summary_offset_start
                : fp;
        if (summary_start < kMcapMagicSize || summary_start > fp) {
          r->warnings_.push_back(p + ": the footer's summary_start " + std::to_string(summary_start) +
                                 " is outside the file; the data section was scanned instead");
        } else if (summary_crc != 0 &&
                   internal::Crc32(0, r->data_ + summary_start, fp + kRecordPrefix + 16 - summary_start) != summary_crc) {
          r->warnings_.push_back(p + ": offset " + std::to_string(summary_start) +
                                 ": the summary section's CRC is wrong; the data section was scanned instead");
        } else {
          try {
            r->ReadSummary(summary_start, end);
            indexed = !r->chunks_.empty();
          } catch (const Error& e) {
            r->warnings_.push_back(std::string(e.what()) + "; the data section was scanned instead");
          }
          if (!indexed) {
            r->schemas_.clear();
            r->channels_.clear();
            r->chunks_.clear();
          }
        }
      }
    }
  }
  if (indexed) {
    r->used_summary_ = true;
    std::sort(r->chunks_.begin(), r->chunks_.end(), [](const Chunk& a, const Chunk& b) { return a.offset < b.offset; });
    for (std::uint32_t i = 0; i < r->chunks_.size(); ++i) r->IndexChunk(i);
  } else {
    r->ScanDataSection();
  }
  for (const McapMessageRef& m : r->messages_)
    if (!r->channels_.count(m.channel_id))
      throw InputError(r->Where(m) + ": message on channel " + std::to_string(m.channel_id) + ", which no channel record defines");
  for (const auto& [id, ch] : r->channels_)
    if (ch.schema_id != 0 && !r->schemas_.count(ch.schema_id))
      throw InputError(p + ": channel record " + ChannelWhere(ch) + " (topic " + ch.topic +
                       "): schema " + std::to_string(ch.schema_id) + " is defined by no schema record");
  std::stable_sort(r->messages_.begin(), r->messages_.end(),
                   [](const McapMessageRef& a, const McapMessageRef& b) { return a.log_time < b.log_time; });
  return r;
}

McapReader::~McapReader() {
  if (data_) ::munmap(const_cast<std::uint8_t*>(data_), size_);
}

namespace {

McapSchema ParseSchema(Cursor c, std::uint64_t offset) {
  McapSchema s;
  s.id = c.Read<std::uint16_t>("schema id");
  s.name = c.String("schema name");
  s.encoding = c.String("schema encoding");
  s.data = c.String("schema data");
  s.record_offset = offset;
  if (s.id == 0) throw InputError(c.what() + ": schema id 0 is reserved");
  return s;
}

McapChannel ParseChannel(Cursor c, std::uint64_t offset) {
  McapChannel ch;
  ch.id = c.Read<std::uint16_t>("channel id");
  ch.schema_id = c.Read<std::uint16_t>("channel schema_id");
  ch.topic = c.String("channel topic");
  ch.message_encoding = c.String("channel message_encoding");
  Cursor meta = c.Sub32("channel metadata");
  while (!meta.done()) {
    std::string k = meta.String("metadata key");
    ch.metadata[k] = meta.String("metadata value");
  }
  ch.record_offset = offset;
  return ch;
}

}  // namespace

void McapReader::ReadSummary(std::uint64_t start, std::uint64_t end) {
  std::uint64_t pos = start;
  while (pos < end) {
    const std::string what = path_.string() + ": summary record at offset " + std::to_string(pos);
    Cursor c(data_ + pos, static_cast<std::size_t>(end - pos), what);
    const auto op = c.Read<std::uint8_t>("opcode");
    const auto len = c.Read<std::uint64_t>("record length");
    Cursor body(c.here(), static_cast<std::size_t>(std::min<std::uint64_t>(len, c.left())), what);
    c.Need(len, "record");
    switch (op) {
      case kOpSchema: {
        McapSchema s = ParseSchema(body, 0);
        schemas_[s.id] = std::move(s);
        break;
      }
      case kOpChannel: {
        McapChannel ch = ParseChannel(body, 0);
        channels_[ch.id] = std::move(ch);
        break;
      }
      case kOpChunkIndex: {
        body.Read<std::uint64_t>("message_start_time");
        body.Read<std::uint64_t>("message_end_time");
        const auto chunk_offset = body.Read<std::uint64_t>("chunk_start_offset");
        const auto chunk_length = body.Read<std::uint64_t>("chunk_length");
        Chunk chunk;
        ParseChunkHeader(chunk_offset, chunk_length, &chunk);
        chunks_.push_back(chunk);
        break;
      }
      default: break;  // statistics, indexes of attachments and metadata: not needed
    }
    pos += kRecordPrefix + len;
  }
  // Schema and channel records of the data section keep their offsets for error messages: find
  // them (cheap: top-level records only, no decompression).
  std::uint64_t p = kMcapMagicSize;
  while (p + kRecordPrefix <= start) {
    std::uint64_t len;
    std::memcpy(&len, data_ + p + 1, sizeof len);
    if (len > start - p - kRecordPrefix) break;
    const std::uint8_t op = data_[p];
    if (op == kOpSchema || op == kOpChannel) {
      std::uint16_t id;
      if (len >= sizeof id) {
        std::memcpy(&id, data_ + p + kRecordPrefix, sizeof id);
        if (op == kOpSchema && schemas_.count(id)) schemas_[id].record_offset = p;
        if (op == kOpChannel && channels_.count(id)) channels_[id].record_offset = p;
      }
    }
    if (op == kOpDataEnd) break;
    p += kRecordPrefix + len;
  }
}

void McapReader::ParseChunkHeader(std::uint64_t offset, std::uint64_t length, Chunk* chunk) const {
  const std::string what = path_.string() + ": chunk record at offset " + std::to_string(offset);
  if (offset < kMcapMagicSize || offset >= size_ || length > size_ - offset || length < kRecordPrefix)
    throw InputError(what + ": outside the file (length " + std::to_string(length) + ")");
  Cursor c(data_ + offset, static_cast<std::size_t>(length), what);
  if (c.Read<std::uint8_t>("opcode") != kOpChunk) throw InputError(what + ": not a chunk record");
  const auto len = c.Read<std::uint64_t>("record length");
  c.Need(len, "chunk");
  Cursor body(c.here(), static_cast<std::size_t>(len), what);
  body.Read<std::uint64_t>("message_start_time");
  body.Read<std::uint64_t>("message_end_time");
  chunk->offset = offset;
  chunk->uncompressed_size = body.Read<std::uint64_t>("uncompressed_size");
  chunk->uncompressed_crc = body.Read<std::uint32_t>("uncompressed_crc");
  chunk->compression = body.String("compression");
  chunk->records_size = body.Read<std::uint64_t>("records length");
  body.Need(chunk->records_size, "records");
  chunk->records_offset = static_cast<std::uint64_t>(body.here() - data_);
}

void McapReader::ScanDataSection() {
  std::uint64_t pos = kMcapMagicSize;
  const std::string p = path_.string();
  while (true) {
    if (pos == size_) {
      warnings_.push_back(p + ": the file ends at offset " + std::to_string(pos) +
                          " without a footer (a recording that was not closed); read every record up to there");
      return;
    }
    if (size_ - pos < kRecordPrefix) {
      warnings_.push_back(p + ": truncated at offset " + std::to_string(pos) + " (a record cut short); read " +
                          std::to_string(messages_.size()) + " messages up to the damage");
      return;
    }
    const std::uint8_t op = data_[pos];
    std::uint64_t len;
    std::memcpy(&len, data_ + pos + 1, sizeof len);
    if (len > size_ - pos - kRecordPrefix) {
      warnings_.push_back(p + ": truncated at offset " + std::to_string(pos) + " (a record of " + std::to_string(len) +
                          " bytes, " + std::to_string(size_ - pos - kRecordPrefix) + " left); read " +
                          std::to_string(messages_.size()) + " messages up to the damage");
      return;
    }
    const std::string what = p + ": record at offset " + std::to_string(pos);
    Cursor body(data_ + pos + kRecordPrefix, static_cast<std::size_t>(len), what);
    switch (op) {
      case kOpFooter: return;
      case kOpDataEnd:  // the summary that follows repeats what was read
        if (size_ < 2 * kMcapMagicSize || std::memcmp(data_ + size_ - kMcapMagicSize, kMcapMagic, kMcapMagicSize) != 0)
          warnings_.push_back(p + ": the file ends without a footer after its data section (offset " +
                              std::to_string(pos) + "); every message of the data section was read");
        return;
      case kOpSchema: {
        McapSchema s = ParseSchema(body, pos);
        schemas_[s.id] = std::move(s);
        break;
      }
      case kOpChannel: {
        McapChannel ch = ParseChannel(body, pos);
        channels_[ch.id] = std::move(ch);
        break;
      }
      case kOpMessage: {
        McapMessageRef m;
        m.channel_id = body.Read<std::uint16_t>("channel_id");
        m.sequence = body.Read<std::uint32_t>("sequence");
        m.log_time = body.Read<std::uint64_t>("log_time");
        m.publish_time = body.Read<std::uint64_t>("publish_time");
        m.offset = pos;
        messages_.push_back(m);
        break;
      }
      case kOpChunk: {
        Chunk chunk;
        ParseChunkHeader(pos, kRecordPrefix + len, &chunk);
        chunks_.push_back(chunk);
        IndexChunk(static_cast<std::uint32_t>(chunks_.size() - 1));
        break;
      }
      default: break;
    }
    pos += kRecordPrefix + len;
  }
}

std::string ChannelWhere(const McapChannel& ch) {
  if (ch.record_offset == 0 && ch.chunk_offset != 0) return "in the chunk record at offset " + std::to_string(ch.chunk_offset);
  return "at offset " + std::to_string(ch.record_offset);
}

std::string McapReader::TopicOf(std::uint16_t channel) const {
  const auto it = channels_.find(channel);
  return it == channels_.end() ? "channel " + std::to_string(channel) : it->second.topic;
}

std::string McapReader::ChunkTopics(const Chunk& chunk, std::string_view records) const {
  // Best effort on data known to be damaged: the channels of the message records that parse.
  std::set<std::string> topics;
  try {
    Cursor c(reinterpret_cast<const std::uint8_t*>(records.data()), records.size(), "");
    while (c.left() >= kRecordPrefix) {
      const auto op = c.Read<std::uint8_t>("");
      const auto len = c.Read<std::uint64_t>("");
      if (len > c.left()) break;
      Cursor body(c.here(), static_cast<std::size_t>(len), "");
      if (op == kOpMessage && len >= 2) topics.insert(TopicOf(body.Read<std::uint16_t>("")));
      c.Bytes(len, "");
    }
  } catch (const Error&) {
  }
  (void)chunk;
  if (topics.empty()) return "topics unknown";
  std::string s = "topic" + std::string(topics.size() > 1 ? "s " : " ");
  bool first = true;
  for (const auto& t : topics) {
    s += (first ? "" : ", ") + t;
    first = false;
  }
  return s;
}

const std::string& McapReader::Decompressed(std::uint32_t index) {
  for (std::size_t i = 0; i < cache_.size(); ++i) {
    if (cache_[i].first == index) {
      if (i + 1 != cache_.size()) std::rotate(cache_.begin() + i, cache_.begin() + i + 1, cache_.end());
      return cache_.back().second;
    }
  }
  const Chunk& chunk = chunks_.at(index);
  const std::string what = path_.string() + ": chunk record at offset " + std::to_string(chunk.offset);
  const std::uint8_t* src = data_ + chunk.records_offset;
  const std::size_t n = static_cast<std::size_t>(chunk.records_size);
  std::string out;
  if (chunk.compression.empty()) {
    if (chunk.uncompressed_size != n)
      throw InputError(what + ": uncompressed chunk of " + std::to_string(n) + " bytes says it has " +
                       std::to_string(chunk.uncompressed_size));
    out.assign(reinterpret_cast<const char*>(src), n);
  } else if (chunk.compression == "zstd") {
    const unsigned long long bound = ZSTD_decompressBound(src, n);
    if (bound == ZSTD_CONTENTSIZE_ERROR) throw InputError(what + ": not a zstd frame (" + TopicsOfRaw(index) + ")");
    if (chunk.uncompressed_size > bound)
      throw InputError(what + ": uncompressed_size " + std::to_string(chunk.uncompressed_size) +
                       " is more than its zstd frames can hold (" + std::to_string(bound) + ")");
    out.resize(static_cast<std::size_t>(chunk.uncompressed_size));
    const std::size_t got = ZSTD_decompress(out.data(), out.size(), src, n);
    if (ZSTD_isError(got)) throw InputError(what + ": zstd: " + ZSTD_getErrorName(got) + " (" + TopicsOfRaw(index) + ")");
    if (got != out.size())
      throw InputError(what + ": decompressed to " + std::to_string(got) + " bytes, not the " +
                       std::to_string(out.size()) + " it says");
  } else if (chunk.compression == "lz4") {
    if (chunk.uncompressed_size > kLz4MaxRatio * n + kLz4MarginBytes)
      throw InputError(what + ": uncompressed_size " + std::to_string(chunk.uncompressed_size) +
                       " is more than " + std::to_string(n) + " bytes of LZ4 can hold");
    out.resize(static_cast<std::size_t>(chunk.uncompressed_size));
    LZ4F_dctx* ctx = nullptr;
    if (LZ4F_isError(LZ4F_createDecompressionContext(&ctx, LZ4F_VERSION))) FUSION_CHECK(false, "LZ4F context");
    std::size_t in_pos = 0, out_pos = 0, hint = 1;
    while (in_pos < n && hint != 0) {
      std::size_t in_size = n - in_pos, out_size = out.size() - out_pos;
      hint = LZ4F_decompress(ctx, out.data() + out_pos, &out_size, src + in_pos, &in_size, nullptr);
      if (LZ4F_isError(hint)) {
        LZ4F_freeDecompressionContext(ctx);
        throw InputError(what + ": lz4: " + LZ4F_getErrorName(hint) + " (" + TopicsOfRaw(index) + ")");
      }
      in_pos += in_size;
      out_pos += out_size;
      if (in_size == 0 && out_size == 0) break;  // no progress: the output is full
    }
    LZ4F_freeDecompressionContext(ctx);
    if (hint != 0 || out_pos != out.size())
      throw InputError(what + ": lz4 frame ends after " + std::to_string(out_pos) + " of its " +
                       std::to_string(out.size()) + " bytes");
  } else {
    throw InputError(what + ": compression '" + chunk.compression + "' is not supported (none, zstd, lz4)");
  }
  if (chunk.uncompressed_crc != 0) {
    const std::uint32_t crc = internal::Crc32(0, out.data(), out.size());
    if (crc != chunk.uncompressed_crc)
      throw InputError(what + ": CRC mismatch (stored " + Hex(chunk.uncompressed_crc) + ", computed " + Hex(crc) + "; " +
                       ChunkTopics(chunk, out) + ")");
  }
  if (cache_.size() >= kChunkCacheSize) cache_.erase(cache_.begin());
  cache_.emplace_back(index, std::move(out));
  return cache_.back().second;
}

std::string McapReader::TopicsOfRaw(std::uint32_t index) const {
  // Compressed data cannot be parsed: the topics the chunk indexes name are not kept, so say
  // which channels the file has.
  (void)index;
  std::string s = "channels of the file:";
  for (const auto& [id, ch] : channels_) s += " " + ch.topic;
  return s;
}

void McapReader::IndexChunk(std::uint32_t index) {
  const std::string& records = Decompressed(index);
  const Chunk& chunk = chunks_[index];
  const std::string what = path_.string() + ": chunk record at offset " + std::to_string(chunk.offset);
  Cursor c(reinterpret_cast<const std::uint8_t*>(records.data()), records.size(), what);
  while (!c.done()) {
    const std::uint64_t rec_offset = static_cast<std::uint64_t>(c.here() - reinterpret_cast<const std::uint8_t*>(records.data()));
    const std::string rwhat = what + ", record at offset " + std::to_string(rec_offset) + " of its records";
    Cursor head(c.here(), c.left(), rwhat);
    const auto op = head.Read<std::uint8_t>("opcode");
    const auto len = head.Read<std::uint64_t>("record length");
    head.Need(len, "record");
    Cursor body(head.here(), static_cast<std::size_t>(len), rwhat);
    switch (op) {
      case kOpSchema: {
        McapSchema s = ParseSchema(body, chunk.offset);
        if (!schemas_.count(s.id)) schemas_[s.id] = std::move(s);
        break;
      }
      case kOpChannel: {
        McapChannel ch = ParseChannel(body, 0);
        ch.chunk_offset = chunk.offset;
        auto it = channels_.find(ch.id);
        if (it == channels_.end()) channels_[ch.id] = std::move(ch);
        else if (it->second.record_offset == 0 && it->second.chunk_offset == 0) it->second.chunk_offset = chunk.offset;
        break;
      }
      case kOpMessage: {
        McapMessageRef m;
        m.channel_id = body.Read<std::uint16_t>("channel_id");
        m.sequence = body.Read<std::uint32_t>("sequence");
        m.log_time = body.Read<std::uint64_t>("log_time");
        m.publish_time = body.Read<std::uint64_t>("publish_time");
        m.chunk = index;
        m.offset = rec_offset;
        messages_.push_back(m);
        break;
      }
      default: break;
    }
    c.Bytes(kRecordPrefix + len, "record");
  }
}

std::string_view McapReader::Payload(const McapMessageRef& ref) {
  const std::uint8_t* base;
  std::size_t size;
  if (ref.chunk == McapMessageRef::kLoose) {
    base = data_;
    size = size_;
  } else {
    const std::string& records = Decompressed(ref.chunk);
    base = reinterpret_cast<const std::uint8_t*>(records.data());
    size = records.size();
  }
  FUSION_CHECK(ref.offset + kRecordPrefix <= size, "message reference outside its records");
  Cursor c(base + ref.offset, size - static_cast<std::size_t>(ref.offset), Where(ref));
  c.Read<std::uint8_t>("opcode");
  const auto len = c.Read<std::uint64_t>("record length");
  c.Need(len, "message");
  constexpr std::uint64_t kMessageHeader = 2 + 4 + 8 + 8;
  if (len < kMessageHeader) throw InputError(Where(ref) + ": message record shorter than its header");
  c.Bytes(kMessageHeader, "message header");
  return c.Bytes(len - kMessageHeader, "message data");
}

std::string McapReader::Where(const McapMessageRef& ref) const {
  if (ref.chunk == McapMessageRef::kLoose) return path_.string() + ": message record at offset " + std::to_string(ref.offset);
  return path_.string() + ": chunk record at offset " + std::to_string(chunks_.at(ref.chunk).offset) +
         ", message record at offset " + std::to_string(ref.offset) + " of its records";
}

}  // namespace fusion::rosbag2
