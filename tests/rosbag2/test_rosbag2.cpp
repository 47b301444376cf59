// fusion::rosbag2 without ROS: the MCAP writer read back by the reader (every compression, with
// and without a summary, cut short, damaged), CDR against hand-computed bytes, the ros2msg schema
// check. The independent readers and writers (npm's @mcap/core and
// @foxglove/rosmsg2-serialization) are in test_rosbag2_tools.cpp.
#include <gtest/gtest.h>

#include <cstring>
#include <fstream>
#include <random>

#include "common/test_paths.hpp"
#include "fusion/core/error.hpp"
#include "fusion/rosbag2/cdr.hpp"
#include "fusion/rosbag2/mcap.hpp"
#include "fusion/rosbag2/ros2msg.hpp"

namespace fs = std::filesystem;
using namespace fusion;
using namespace fusion::rosbag2;

namespace {

constexpr int kMessages = 600;
constexpr std::size_t kSmallChunkBytes = 4096;  // many chunks from a few hundred messages

// Message i: channel i % 3, time 1000 + 10 i (channel 2 lags by 15 ns, so times interleave out of
// file order), a payload of (i * 37) % 300 bytes derived from i.
std::uint64_t TimeOf(int i) { return 1000 + 10 * static_cast<std::uint64_t>(i) + (i % 3 == 2 ? 0 : 15); }
std::string PayloadOf(int i) {
  std::string s(static_cast<std::size_t>((i * 37) % 300), '\0');
  for (std::size_t k = 0; k < s.size(); ++k) s[k] = static_cast<char>((i * 7 + k * 13) & 0xff);
  return s;
}
const char* const kTopics[] = {"/a", "/b", "/c"};

fs::path WriteTestFile(const fs::path& path, McapCompression compression) {
  McapWriterOptions o;
  o.compression = compression;
  o.chunk_size_bytes = kSmallChunkBytes;
  McapWriter w(path, o);
  const std::uint16_t schema = w.AddSchema("test/msg/Blob", "ros2msg", "uint8[] data\n");
  std::uint16_t ch[3];
  for (int c = 0; c < 3; ++c) ch[c] = w.AddChannel(kTopics[c], "cdr", schema, {{"k", "v" + std::to_string(c)}});
  for (int i = 0; i < kMessages; ++i) w.Write(ch[i % 3], TimeOf(i), TimeOf(i) + 1, PayloadOf(i));
  w.Close();
  return path;
}

std::string ReadAll(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}
void WriteAll(const fs::path& p, const std::string& bytes) { std::ofstream(p, std::ios::binary) << bytes; }

// Every message comes back, in time order, stable for equal times, with its payload.
void ExpectAllMessages(McapReader& r, int count) {
  ASSERT_EQ(static_cast<int>(r.messages().size()), count);
  std::vector<int> order(count);
  for (int i = 0; i < count; ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(), [](int a, int b) { return TimeOf(a) < TimeOf(b); });
  for (int k = 0; k < count; ++k) {
    const int i = order[k];
    const McapMessageRef& m = r.messages()[k];
    ASSERT_EQ(m.log_time, TimeOf(i)) << k;
    EXPECT_EQ(m.publish_time, TimeOf(i) + 1);
    EXPECT_EQ(r.channels().at(m.channel_id).topic, kTopics[i % 3]);
    ASSERT_EQ(std::string(r.Payload(m)), PayloadOf(i)) << "message " << i;
  }
}

}  // namespace

class McapRoundTrip : public ::testing::TestWithParam<McapCompression> {};

TEST_P(McapRoundTrip, EveryMessageBackInTimeOrderThroughTheSummary) {
  const fs::path f = WriteTestFile(fusion::test::ScratchDir() / "t.mcap", GetParam());
  auto r = McapReader::Open(f);
  EXPECT_TRUE(r->used_summary());
  EXPECT_TRUE(r->warnings().empty());
  EXPECT_GT(r->chunk_count(), 10u);
  EXPECT_EQ(r->profile(), "ros2");
  ASSERT_EQ(r->schemas().size(), 1u);
  EXPECT_EQ(r->schemas().begin()->second.name, "test/msg/Blob");
  ASSERT_EQ(r->channels().size(), 3u);
  EXPECT_EQ(r->channels().at(1).metadata.at("k"), "v1");
  ExpectAllMessages(*r, kMessages);
}

TEST_P(McapRoundTrip, WithoutSummaryTheDataSectionIsScanned) {
  const fs::path dir = fusion::test::ScratchDir();
  const fs::path f = WriteTestFile(dir / "t.mcap", GetParam());
  // Cut the file right after its DataEnd record (where the summary starts): what a recorder that
  // died after its last chunk leaves.
  std::string bytes = ReadAll(f);
  std::uint64_t summary_start;
  std::memcpy(&summary_start, bytes.data() + bytes.size() - 8 - 20, sizeof summary_start);
  ASSERT_GT(summary_start, 0u);
  WriteAll(dir / "cut.mcap", bytes.substr(0, summary_start));
  auto r = McapReader::Open(dir / "cut.mcap");
  EXPECT_FALSE(r->used_summary());
  ASSERT_EQ(r->warnings().size(), 1u);
  EXPECT_NE(r->warnings()[0].find("without a footer"), std::string::npos) << r->warnings()[0];
  ExpectAllMessages(*r, kMessages);
}

INSTANTIATE_TEST_SUITE_P(Compressions, McapRoundTrip,
                         ::testing::Values(McapCompression::kNone, McapCompression::kZstd, McapCompression::kLz4),
                         [](const ::testing::TestParamInfo<McapCompression>& info) {
                           return std::string(info.param == McapCompression::kNone   ? "none"
                                              : info.param == McapCompression::kZstd ? "zstd"
                                                                                     : "lz4");
                         });

TEST(McapReader, TruncatedFileIsReadUpToTheLastCompleteChunk) {
  const fs::path dir = fusion::test::ScratchDir();
  const fs::path f = WriteTestFile(dir / "t.mcap", McapCompression::kZstd);
  const std::string bytes = ReadAll(f);
  auto full = McapReader::Open(f);
  const std::size_t cut = bytes.size() / 2;
  // Ground truth from the intact file: the messages whose chunk record ends before the cut.
  int expected = 0;
  for (const auto& m : full->messages()) {
    const auto& c = full->chunks()[m.chunk];
    if (c.records_offset + c.records_size <= cut) ++expected;
  }
  ASSERT_GT(expected, 0);
  ASSERT_LT(expected, kMessages);
  WriteAll(dir / "cut.mcap", bytes.substr(0, cut));
  auto r = McapReader::Open(dir / "cut.mcap");
  ASSERT_EQ(r->warnings().size(), 1u);
  EXPECT_NE(r->warnings()[0].find("truncated at offset"), std::string::npos) << r->warnings()[0];
  EXPECT_NE(r->warnings()[0].find("read " + std::to_string(expected) + " messages"), std::string::npos) << r->warnings()[0];
  ASSERT_EQ(static_cast<int>(r->messages().size()), expected);
  for (const auto& m : r->messages()) EXPECT_EQ(r->Payload(m).size(), full->Payload(m).size());
}

TEST(McapReader, WrongChunkCrcIsAnErrorNamingOffsetAndTopics) {
  const fs::path dir = fusion::test::ScratchDir();
  std::string bytes = ReadAll(WriteTestFile(dir / "t.mcap", McapCompression::kNone));
  auto intact = McapReader::Open(dir / "t.mcap");
  const auto& c = intact->chunks()[3];
  bytes[c.records_offset + c.records_size / 2] ^= 0x40;
  WriteAll(dir / "bad.mcap", bytes);
  try {
    McapReader::Open(dir / "bad.mcap");
    FAIL() << "no error";
  } catch (const Error& e) {
    const std::string m = e.what();
    EXPECT_EQ(e.code(), ExitCode::kInvalidInput);
    EXPECT_NE(m.find("bad.mcap: chunk record at offset " + std::to_string(c.offset)), std::string::npos) << m;
    EXPECT_NE(m.find("CRC mismatch"), std::string::npos) << m;
    EXPECT_NE(m.find("/a"), std::string::npos) << m;
  }
}

TEST(McapReader, ChunkSizeLargerThanItsFramesCanHoldIsRefusedBeforeAllocating) {
  const fs::path dir = fusion::test::ScratchDir();
  for (McapCompression comp : {McapCompression::kZstd, McapCompression::kLz4, McapCompression::kNone}) {
    std::string bytes = ReadAll(WriteTestFile(dir / "t.mcap", comp));
    auto intact = McapReader::Open(dir / "t.mcap");
    const std::uint64_t huge = 1ull << 60;  // an exabyte: allocating it would abort
    std::memcpy(&bytes[intact->chunks()[0].offset + 9 + 16], &huge, sizeof huge);
    WriteAll(dir / "huge.mcap", bytes);
    try {
      McapReader::Open(dir / "huge.mcap");
      FAIL() << "no error";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("offset " + std::to_string(intact->chunks()[0].offset)), std::string::npos)
          << e.what();
    }
  }
}

TEST(McapReader, NotMcapAndDamagedBytesAreErrorsNeverCrashes) {
  const fs::path dir = fusion::test::ScratchDir();
  WriteAll(dir / "text.mcap", "hello, this is not an MCAP file\n");
  try {
    McapReader::Open(dir / "text.mcap");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("text.mcap: offset 0: not an MCAP file"), std::string::npos) << e.what();
  }
  // Random byte changes and cuts of a valid file: each either reads or is an Error.
  const std::string bytes = ReadAll(WriteTestFile(dir / "t.mcap", McapCompression::kZstd));
  std::mt19937 rng(7);
  int errors = 0, reads = 0;
  constexpr int kTrials = 150;
  for (int trial = 0; trial < kTrials; ++trial) {
    std::string b = bytes;
    const int flips = 1 + static_cast<int>(rng() % 4);
    for (int k = 0; k < flips; ++k) b[rng() % b.size()] = static_cast<char>(rng());
    if (trial % 3 == 0) b.resize(rng() % b.size());
    WriteAll(dir / "fuzz.mcap", b);
    try {
      auto r = McapReader::Open(dir / "fuzz.mcap");
      for (const auto& m : r->messages()) r->Payload(m);
      ++reads;
    } catch (const Error&) {
      ++errors;
    }
  }
  EXPECT_EQ(errors + reads, kTrials);
  EXPECT_GT(errors, 0);
}

TEST(Cdr, LayoutMatchesXcdr1ByHand) {
  CdrWriter w;
  w.Write<std::uint8_t>(7);
  w.Write<double>(1.5);
  w.WriteString("ab");
  const std::vector<std::uint16_t> seq = {1, 2, 3};
  w.WriteCount(seq.size());
  w.WriteArray(seq.data(), seq.size());
  // header | u8 | 7 pad (double aligned to 8 from the end of the header) | double | u32 3 "ab\0"
  // | 1 pad to 4 | u32 count 3 | three u16
  const std::uint8_t expected[] = {0, 1, 0, 0, 7, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0xf8, 0x3f,
                                   3, 0, 0, 0, 'a', 'b', 0, 0, 3, 0, 0, 0, 1, 0, 2, 0, 3, 0};
  ASSERT_EQ(w.buffer().size(), sizeof expected);
  EXPECT_EQ(std::memcmp(w.buffer().data(), expected, sizeof expected), 0);
  CdrReader r(expected, sizeof expected, "test");
  EXPECT_EQ(r.Read<std::uint8_t>(), 7);
  EXPECT_EQ(r.Read<double>(), 1.5);
  EXPECT_EQ(r.ReadString(), "ab");
  std::vector<std::uint16_t> back(r.ReadCount(2));
  r.ReadArray(back.data(), back.size());
  EXPECT_EQ(back, seq);
  EXPECT_EQ(r.left(), 0u);
}

TEST(Cdr, CountsAndLengthsBeyondTheDataAreErrors) {
  // A sequence count of 2^32 - 1 in 8 bytes: refused before any vector is sized.
  const std::uint8_t huge_count[] = {0, 1, 0, 0, 0xff, 0xff, 0xff, 0xff, 1, 2, 3, 4};
  CdrReader r(huge_count, sizeof huge_count, "bag.mcap: /scan");
  try {
    r.ReadCount(4);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("bag.mcap: /scan"), std::string::npos);
  }
  const std::uint8_t long_string[] = {0, 1, 0, 0, 100, 0, 0, 0, 'a', 0};
  CdrReader s(long_string, sizeof long_string, "x");
  EXPECT_THROW(s.ReadString(), Error);
  const std::uint8_t not_cdr[] = {0, 7, 0, 0, 1};
  EXPECT_THROW(CdrReader(not_cdr, sizeof not_cdr, "x"), Error);
  const std::uint8_t big_endian[] = {0, 0, 0, 0, 0, 0, 1, 2};
  CdrReader be(big_endian, sizeof big_endian, "x");
  EXPECT_EQ(be.Read<std::uint32_t>(), 0x102u);
}

TEST(Ros2Msg, OwnDefinitionsAreCompatibleAndChangedOnesAreNot) {
  for (const char* type : {"sensor_msgs/msg/Image", "sensor_msgs/msg/CameraInfo", "sensor_msgs/msg/LaserScan",
                           "sensor_msgs/msg/CompressedImage", "nav_msgs/msg/Odometry", "nav_msgs/msg/OccupancyGrid",
                           "tf2_msgs/msg/TFMessage", "geometry_msgs/msg/Twist", "geometry_msgs/msg/TwistStamped",
                           "geometry_msgs/msg/PoseStamped"}) {
    const auto def = Ros2MessageDefinition(type);
    ASSERT_TRUE(def) << type;
    EXPECT_EQ(Ros2SchemaMismatch(type, "ros2msg", *def), "") << type;
    EXPECT_EQ(Ros2SchemaMismatch(Ros1TypeName(type), "ros2msg", *def), "") << type;
  }
  const std::string scan = *Ros2MessageDefinition("sensor_msgs/msg/LaserScan");
  // Comments, constants, defaults and spacing do not matter.
  std::string commented = "# a comment\nuint8 SOME_CONSTANT=3\n" + scan;
  commented.replace(commented.find("float32 angle_min"), 17, "float32   angle_min  # radians");
  EXPECT_EQ(Ros2SchemaMismatch("sensor_msgs/msg/LaserScan", "ros2msg", commented), "");
  std::string changed = scan;
  changed.replace(changed.find("float32[] ranges"), 16, "float64[] ranges");
  EXPECT_NE(Ros2SchemaMismatch("sensor_msgs/msg/LaserScan", "ros2msg", changed).find("ranges"), std::string::npos);
  std::string nested = *Ros2MessageDefinition("nav_msgs/msg/Odometry");
  nested.replace(nested.find("float64 w"), 9, "float32 w");  // inside Quaternion's section
  EXPECT_NE(Ros2SchemaMismatch("nav_msgs/msg/Odometry", "ros2msg", nested).find("Quaternion"), std::string::npos);
  EXPECT_NE(Ros2SchemaMismatch("sensor_msgs/msg/LaserScan", "ros2idl", "module sensor_msgs {};"), "");
  EXPECT_NE(Ros2SchemaMismatch("my_msgs/msg/Custom", "ros2msg", "int32 a\n"), "");
  EXPECT_EQ(Ros2SchemaMismatch("sensor_msgs/msg/Image", "", ""), "");  // SQLite bags store none
}
