// The PNG fast path (io::PngReader) against OpenCV's decoder (libpng + zlib, the independent
// reference): bit-identical pixels on real depth PNGs, on PNGs written by cv::imwrite at every
// compression level and strategy, and on PNGs written here with each of the five filter types
// (and all mixed), split IDATs and extra chunks; the kinds it leaves to OpenCV decode as OpenCV
// does; broken files are errors naming the file.
#include <gtest/gtest.h>
#include <libdeflate.h>

#include <cstring>
#include <fstream>
#include <functional>
#include <opencv2/imgcodecs.hpp>
#include <random>
#include <string>
#include <tuple>
#include <vector>

#include "common/expect_error.hpp"
#include "common/test_paths.hpp"
#include "fusion/core/error.hpp"
#include "fusion/io/images.hpp"

namespace fusion::io {
namespace {
namespace fs = std::filesystem;
using Bytes = std::vector<std::uint8_t>;

using fusion::testing::InputErrorOf;

void WriteBytes(const fs::path& p, const Bytes& b) {
  std::ofstream(p, std::ios::binary).write(reinterpret_cast<const char*>(b.data()), static_cast<std::streamsize>(b.size()));
}

bool Identical(const cv::Mat& a, const cv::Mat& b) {
  if (a.size() != b.size() || a.type() != b.type()) return false;
  for (int v = 0; v < a.rows; ++v)
    if (std::memcmp(a.ptr(v), b.ptr(v), a.cols * a.elemSize()) != 0) return false;
  return true;
}

/// Decodes `path` with our reader and with cv::imread(IMREAD_UNCHANGED); expects identical pixels.
PngPath ExpectSameAsOpenCv(const fs::path& path) {
  const cv::Mat reference = cv::imread(path.string(), cv::IMREAD_UNCHANGED);
  EXPECT_FALSE(reference.empty()) << path;
  cv::Mat ours;
  const PngPath p = PngReader().Read(path, &ours);
  EXPECT_TRUE(Identical(ours, reference)) << path;
  return p;
}

/// A depth-like 16-bit image: smooth surfaces, noise, holes (0), all byte values in use.
cv::Mat NoisyDepth(int w, int h, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, 6.0);
  cv::Mat m(h, w, CV_16UC1);
  for (int v = 0; v < h; ++v)
    for (int u = 0; u < w; ++u) {
      double z = 900.0 + 3.0 * u + 40.0 * std::sin(v * 0.2) + noise(rng);
      if ((u * 7 + v * 3) % 23 == 0) z = 0.0;   // holes
      if (u > w / 2 && v < h / 3) z = 65535.0 - u;  // high byte near 0xff
      m.at<std::uint16_t>(v, u) = static_cast<std::uint16_t>(std::clamp(z, 0.0, 65535.0));
    }
  return m;
}

cv::Mat Noise8(int w, int h, int channels, unsigned seed) {
  std::mt19937 rng(seed);
  cv::Mat m(h, w, CV_8UC(channels));
  for (int v = 0; v < h; ++v)
    for (int i = 0; i < w * channels; ++i) m.ptr<std::uint8_t>(v)[i] = static_cast<std::uint8_t>((i * 5 + v * 3) % 200 + rng() % 56);
  return m;
}

// ---- a PNG writer for the tests: chosen filter per row, libdeflate compression, chunk layout ----

void PutBe32(Bytes* b, std::uint32_t v) {
  for (int s = 24; s >= 0; s -= 8) b->push_back(static_cast<std::uint8_t>(v >> s));
}
void PutChunk(Bytes* png, const char* type, const Bytes& body) {
  PutBe32(png, static_cast<std::uint32_t>(body.size()));
  const size_t start = png->size();
  png->insert(png->end(), type, type + 4);
  png->insert(png->end(), body.begin(), body.end());
  PutBe32(png, static_cast<std::uint32_t>(libdeflate_crc32(0, png->data() + start, body.size() + 4)));
}

int PaethRef(int a, int b, int c) {  // PNG spec 9.4, written as the spec writes it
  const int p = a + b - c, pa = std::abs(p - a), pb = std::abs(p - b), pc = std::abs(p - c);
  if (pa <= pb && pa <= pc) return a;
  if (pb <= pc) return b;
  return c;
}

/// Forward filter of one row (raw bytes; prev = previous raw row or zeros).
Bytes FilterRow(int f, const std::uint8_t* x, const std::uint8_t* prev, size_t n, size_t bpp) {
  Bytes out(n + 1);
  out[0] = static_cast<std::uint8_t>(f);
  for (size_t i = 0; i < n; ++i) {
    const int a = i >= bpp ? x[i - bpp] : 0, b = prev[i], c = i >= bpp ? prev[i - bpp] : 0;
    int pred = 0;
    if (f == 1) pred = a;
    if (f == 2) pred = b;
    if (f == 3) pred = (a + b) / 2;
    if (f == 4) pred = PaethRef(a, b, c);
    out[i + 1] = static_cast<std::uint8_t>(x[i] - pred);
  }
  return out;
}

/// Raw PNG bytes of a cv::Mat (big-endian 16-bit, RGB order) as rows.
std::vector<Bytes> RawRows(const cv::Mat& m) {
  std::vector<Bytes> rows;
  for (int v = 0; v < m.rows; ++v) {
    Bytes r;
    for (int u = 0; u < m.cols; ++u) {
      if (m.depth() == CV_16U) {
        const std::uint16_t d = m.at<std::uint16_t>(v, u);
        r.push_back(static_cast<std::uint8_t>(d >> 8));
        r.push_back(static_cast<std::uint8_t>(d & 0xff));
      } else if (m.channels() == 3) {
        const cv::Vec3b p = m.at<cv::Vec3b>(v, u);
        r.insert(r.end(), {p[2], p[1], p[0]});
      } else {
        r.push_back(m.at<std::uint8_t>(v, u));
      }
    }
    rows.push_back(r);
  }
  return rows;
}

struct PngLayout {
  int filter = 0;            ///< 0..4 for every row, 5 = row v uses filter v % 5
  int level = 6;             ///< libdeflate level 0..12
  size_t idat_split = 0;     ///< > 0: IDAT chunks of this many bytes
  bool extra_chunks = false; ///< tEXt before and after the image data
};

Bytes Compress(const Bytes& raw, int level) {
  libdeflate_compressor* c = libdeflate_alloc_compressor(level);
  Bytes z(libdeflate_zlib_compress_bound(c, raw.size()));
  z.resize(libdeflate_zlib_compress(c, raw.data(), raw.size(), z.data(), z.size()));
  libdeflate_free_compressor(c);
  return z;
}

Bytes Ihdr(int w, int h, int bit_depth, int color_type, int interlace) {
  Bytes ihdr;
  PutBe32(&ihdr, static_cast<std::uint32_t>(w));
  PutBe32(&ihdr, static_cast<std::uint32_t>(h));
  ihdr.insert(ihdr.end(), {static_cast<std::uint8_t>(bit_depth), static_cast<std::uint8_t>(color_type), 0, 0,
                           static_cast<std::uint8_t>(interlace)});
  return ihdr;
}

Bytes Assemble(const Bytes& ihdr, const Bytes& z, const PngLayout& layout, const std::vector<std::pair<const char*, Bytes>>& before = {}) {
  Bytes png = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  PutChunk(&png, "IHDR", ihdr);
  for (const auto& [type, body] : before) PutChunk(&png, type, body);
  const Bytes text = {'C', 'o', 'm', 'm', 'e', 'n', 't', 0, 'x'};
  if (layout.extra_chunks) PutChunk(&png, "tEXt", text);
  const size_t step = layout.idat_split > 0 ? layout.idat_split : std::max<size_t>(z.size(), 1);
  for (size_t o = 0; o < z.size(); o += step)
    PutChunk(&png, "IDAT", Bytes(z.begin() + o, z.begin() + std::min(z.size(), o + step)));
  if (layout.extra_chunks) PutChunk(&png, "tEXt", text);
  PutChunk(&png, "IEND", {});
  return png;
}

Bytes EncodePng(const cv::Mat& m, const PngLayout& layout) {
  const int bit_depth = m.depth() == CV_16U ? 16 : 8;
  const size_t bpp = m.elemSize();
  const std::vector<Bytes> rows = RawRows(m);
  Bytes raw;
  Bytes zeros(rows[0].size(), 0);
  for (size_t v = 0; v < rows.size(); ++v) {
    const int f = layout.filter == 5 ? static_cast<int>(v % 5) : layout.filter;
    const Bytes fr = FilterRow(f, rows[v].data(), v ? rows[v - 1].data() : zeros.data(), rows[v].size(), bpp);
    raw.insert(raw.end(), fr.begin(), fr.end());
  }
  return Assemble(Ihdr(m.cols, m.rows, bit_depth, m.channels() == 3 ? 2 : 0, 0), Compress(raw, layout.level), layout);
}

/// Adam7-interlaced, filter None: a kind the fast path leaves to OpenCV.
Bytes EncodeInterlaced16(const cv::Mat& m) {
  static const int x0[7] = {0, 4, 0, 2, 0, 1, 0}, y0[7] = {0, 0, 4, 0, 2, 0, 1};
  static const int dx[7] = {8, 8, 4, 4, 2, 2, 1}, dy[7] = {8, 8, 8, 4, 4, 2, 2};
  Bytes raw;
  for (int p = 0; p < 7; ++p) {
    if (x0[p] >= m.cols || y0[p] >= m.rows) continue;
    for (int v = y0[p]; v < m.rows; v += dy[p]) {
      raw.push_back(0);
      for (int u = x0[p]; u < m.cols; u += dx[p]) {
        const std::uint16_t d = m.at<std::uint16_t>(v, u);
        raw.push_back(static_cast<std::uint8_t>(d >> 8));
        raw.push_back(static_cast<std::uint8_t>(d & 0xff));
      }
    }
  }
  return Assemble(Ihdr(m.cols, m.rows, 16, 0, 1), Compress(raw, 6), {});
}

// ---------------------------------------------------------------------------------------------

TEST(PngReader, RealDepthPngsOfTheDatasetsDecodeLikeOpenCv) {
  int n = 0;
  for (const auto& e : fs::directory_iterator(test::DatasetsDir() / "depth")) {
    if (e.path().extension() != ".png") continue;
    EXPECT_EQ(ExpectSameAsOpenCv(e.path()), PngPath::kFast) << e.path();
    if (e.path().filename().string().find("_color") != std::string::npos) {
      // The colour frame beside TUM's depth frame (tests/ros bags carry it): no depth image.
      EXPECT_THROW(ReadDepthImage(e.path()), Error) << e.path();
      continue;
    }
    cv::Mat d = ReadDepthImage(e.path());
    EXPECT_EQ(d.type(), CV_16UC1);
    ++n;
  }
  EXPECT_GE(n, 2);
}

TEST(PngReader, OpenCvWrittenPngsAtEveryLevelAndStrategy) {
  const fs::path dir = test::ScratchDir();
  const std::vector<cv::Mat> images = {NoisyDepth(173, 61, 1), Noise8(97, 33, 1, 2), Noise8(97, 33, 3, 3)};
  for (size_t k = 0; k < images.size(); ++k) {
    std::vector<std::vector<int>> params = {{}};  // OpenCV's default: level 1, Z_RLE, Sub filter
    for (int level = 0; level <= 9; ++level) params.push_back({cv::IMWRITE_PNG_COMPRESSION, level});
    for (int strategy = 0; strategy <= 4; ++strategy) params.push_back({cv::IMWRITE_PNG_STRATEGY, strategy});
    for (size_t j = 0; j < params.size(); ++j) {
      const fs::path p = dir / ("img" + std::to_string(k) + "_" + std::to_string(j) + ".png");
      ASSERT_TRUE(cv::imwrite(p.string(), images[k], params[j]));
      EXPECT_EQ(ExpectSameAsOpenCv(p), PngPath::kFast) << p;
      cv::Mat ours;
      PngReader().Read(p, &ours);
      EXPECT_TRUE(Identical(ours, images[k])) << p;
    }
  }
}

TEST(PngReader, EveryFilterTypeLevelAndChunkLayout) {
  const fs::path dir = test::ScratchDir();
  const std::vector<cv::Mat> images = {NoisyDepth(131, 47, 4), Noise8(61, 29, 1, 5), Noise8(61, 29, 3, 6),
                                       NoisyDepth(1, 5, 7), NoisyDepth(9, 1, 8)};
  PngReader reader;  // one reader for all: its buffers are reused across sizes and types
  cv::Mat ours;
  int files = 0;
  for (size_t k = 0; k < images.size(); ++k)
    for (int filter = 0; filter <= 5; ++filter)
      for (int level : {0, 1, 6, 12})
        for (size_t split : {size_t{0}, size_t{97}})
          for (bool extra : {false, true}) {
            const PngLayout layout{filter, level, split, extra};
            const fs::path p = dir / ("f" + std::to_string(files++) + ".png");
            WriteBytes(p, EncodePng(images[k], layout));
            const cv::Mat reference = cv::imread(p.string(), cv::IMREAD_UNCHANGED);
            ASSERT_TRUE(Identical(reference, images[k])) << "the test's encoder is wrong: " << p;
            EXPECT_EQ(reader.Read(p, &ours), PngPath::kFast);
            EXPECT_TRUE(Identical(ours, images[k])) << p << " filter " << filter << " level " << level;
          }
}

TEST(PngReader, KindsOutsideTheFastPathDecodeAsOpenCvDoes) {
  const fs::path dir = test::ScratchDir();
  // RGBA, 16-bit RGB: cv::imwrite writes them.
  cv::Mat rgba = Noise8(23, 17, 4, 9);
  cv::Mat rgb16(11, 13, CV_16UC3, cv::Scalar(1000, 40000, 7));
  ASSERT_TRUE(cv::imwrite((dir / "rgba.png").string(), rgba));
  ASSERT_TRUE(cv::imwrite((dir / "rgb16.png").string(), rgb16));
  EXPECT_EQ(ExpectSameAsOpenCv(dir / "rgba.png"), PngPath::kOpenCv);
  EXPECT_EQ(ExpectSameAsOpenCv(dir / "rgb16.png"), PngPath::kOpenCv);
  // Interlaced 16-bit gray.
  const cv::Mat depth = NoisyDepth(37, 21, 10);
  WriteBytes(dir / "interlaced.png", EncodeInterlaced16(depth));
  EXPECT_EQ(ExpectSameAsOpenCv(dir / "interlaced.png"), PngPath::kOpenCv);
  EXPECT_TRUE(Identical(ReadDepthImage(dir / "interlaced.png"), depth));
  // Gray with a tRNS chunk.
  const Bytes trns = {0x00, 0x07};
  {
    const cv::Mat g = Noise8(19, 7, 1, 11);
    Bytes raw;
    for (const Bytes& r : RawRows(g)) {
      raw.push_back(0);
      raw.insert(raw.end(), r.begin(), r.end());
    }
    WriteBytes(dir / "trns.png", Assemble(Ihdr(19, 7, 8, 0, 0), Compress(raw, 6), {}, {{"tRNS", trns}}));
    EXPECT_EQ(ExpectSameAsOpenCv(dir / "trns.png"), PngPath::kOpenCv);
  }
  // Not a PNG at all: a binary PGM (maps are read through ReadImage).
  const cv::Mat map = Noise8(15, 9, 1, 12);
  ASSERT_TRUE(cv::imwrite((dir / "map.pgm").string(), map));
  EXPECT_EQ(ExpectSameAsOpenCv(dir / "map.pgm"), PngPath::kOpenCv);
  EXPECT_TRUE(Identical(ReadImage(dir / "map.pgm"), map));
}

TEST(PngReader, BrokenFilesAreErrorsNamingTheFileAndTheFault) {
  const fs::path dir = test::ScratchDir();
  const cv::Mat depth = NoisyDepth(64, 24, 13);
  const Bytes good = EncodePng(depth, {5, 6, 300, true});
  PngReader reader;
  cv::Mat out;
  // Cut anywhere before the end of IEND: an error, never a crash or a partial image; libpng agrees.
  for (size_t cut = 0; cut + 1 < good.size(); cut += (cut < 64 ? 1 : 37)) {
    const fs::path p = dir / "cut.png";
    WriteBytes(p, Bytes(good.begin(), good.begin() + cut));
    EXPECT_TRUE(cv::imread(p.string(), cv::IMREAD_UNCHANGED).empty()) << "libpng decodes a file cut at " << cut;
    const std::string e = InputErrorOf([&] { reader.Read(p, &out); });
    EXPECT_NE(e.find("cut.png: image does not decode"), std::string::npos) << e;
  }
  auto expect_fault = [&](const Bytes& bytes, const std::string& name, const std::string& fault) {
    const fs::path p = dir / name;
    WriteBytes(p, bytes);
    EXPECT_TRUE(cv::imread(p.string(), cv::IMREAD_UNCHANGED).empty()) << name << ": libpng decodes it";
    const std::string e = InputErrorOf([&] { ReadDepthImage(p); });
    EXPECT_NE(e.find(name + ": image does not decode"), std::string::npos) << e;
    EXPECT_NE(e.find(fault), std::string::npos) << e;
  };
  // A flipped bit in the compressed data: the chunk's CRC catches it.
  const size_t idat_body = 8 + 25 + 21 + 8;  // signature, IHDR, tEXt, IDAT length + type
  Bytes flipped = good;
  flipped[idat_body + 40] ^= 0x10;
  expect_fault(flipped, "crc.png", "CRC of chunk 'IDAT'");
  // A bad IHDR CRC.
  Bytes bad_ihdr = good;
  bad_ihdr[8 + 8 + 4] ^= 0x01;  // a bit of the height
  expect_fault(bad_ihdr, "ihdr.png", "CRC of chunk 'IHDR'");
  // Garbage deflate data with valid CRCs.
  const Bytes ihdr = Ihdr(depth.cols, depth.rows, 16, 0, 0);
  Bytes garbage(500);
  for (size_t i = 0; i < garbage.size(); ++i) garbage[i] = static_cast<std::uint8_t>(i * 131 + 7);
  garbage[0] = 0x78;
  garbage[1] = 0x9c;
  expect_fault(Assemble(ihdr, garbage, {}), "deflate.png", "compressed image data");
  // Too little image data for the IHDR's size (a valid stream of fewer rows).
  std::vector<Bytes> rows = RawRows(depth);
  Bytes raw;
  for (size_t v = 0; v + 3 < rows.size(); ++v) {
    raw.push_back(0);
    raw.insert(raw.end(), rows[v].begin(), rows[v].end());
  }
  expect_fault(Assemble(ihdr, Compress(raw, 6), {}), "short.png", "truncated image data");
  // A filter byte that is not 0..4.
  raw.clear();
  for (size_t v = 0; v < rows.size(); ++v) {
    raw.push_back(v == 5 ? 7 : 0);
    raw.insert(raw.end(), rows[v].begin(), rows[v].end());
  }
  expect_fault(Assemble(ihdr, Compress(raw, 6), {}), "filter.png", "row 5 has filter type 7");
  // Stored (level-0) streams, read in place from the chunks: every fault still named.
  raw.clear();
  for (size_t v = 0; v < rows.size(); ++v) {
    raw.push_back(0);
    raw.insert(raw.end(), rows[v].begin(), rows[v].end());
  }
  const Bytes stored = Compress(raw, 0);
  ASSERT_EQ(stored[2] & 0x06, 0) << "libdeflate level 0 must write stored blocks";
  WriteBytes(dir / "stored.png", Assemble(ihdr, stored, {0, 0, 77, false}));
  EXPECT_TRUE(Identical(ReadDepthImage(dir / "stored.png"), depth));
  Bytes bad_adler = stored;
  bad_adler.back() ^= 0x01;
  expect_fault(Assemble(ihdr, bad_adler, {0, 0, 77, false}), "adler.png", "compressed image data");
  Bytes bad_nlen = stored;
  bad_nlen[5] ^= 0x01;  // NLEN of the first block no longer ~LEN
  expect_fault(Assemble(ihdr, bad_nlen, {}), "nlen.png", "compressed image data");
  expect_fault(Assemble(ihdr, Compress(Bytes(raw.begin(), raw.end() - 3 * (rows[0].size() + 1)), 0), {}),
               "stored_short.png", "truncated image data");
  // No IDAT.
  expect_fault(Assemble(ihdr, {}, {}), "noidat.png", "no IDAT");
  // Missing file; not a PNG.
  EXPECT_NE(InputErrorOf([&] { ReadDepthImage(dir / "missing.png"); }).find("missing.png: file is missing"),
            std::string::npos);
  WriteBytes(dir / "text.png", Bytes{'h', 'e', 'l', 'l', 'o'});
  EXPECT_NE(InputErrorOf([&] { ReadDepthImage(dir / "text.png"); }).find("text.png: image does not decode"),
            std::string::npos);
  // An 8-bit PNG where depth is expected.
  WriteBytes(dir / "gray8.png", EncodePng(Noise8(8, 8, 1, 14), {}));
  EXPECT_NE(InputErrorOf([&] { ReadDepthImage(dir / "gray8.png"); }).find("gray8.png: expected a 16-bit"), std::string::npos);
}

// Issue 20: a 50 kB PNG whose IHDR claims 65535 x 65535 16-bit made the reader allocate 8.6 GB
// for the rows before it looked at the data (30000 x 30000: 1.8 GB zeroed, then the right error).
// What IHDR claims is checked against what the file's bytes can inflate to, before allocating;
// also for the kinds OpenCV decodes (here interlaced).
TEST(PngReader, AnIhdrClaimingMorePixelsThanTheFileCanHoldIsRefusedBeforeAllocating) {
  const fs::path dir = test::ScratchDir();
  PngReader reader;
  cv::Mat out;
  Bytes noise(50000);
  for (size_t i = 0; i < noise.size(); ++i) noise[i] = static_cast<std::uint8_t>((i * 2654435761u) >> 13);
  for (const auto& [w, h, interlace] :
       {std::tuple{65535, 65535, 0}, std::tuple{30000, 30000, 0}, std::tuple{65535, 65535, 1}}) {
    const std::string name = "huge_" + std::to_string(w) + "_" + std::to_string(interlace) + ".png";
    WriteBytes(dir / name, Assemble(Ihdr(w, h, 16, 0, interlace), Compress(noise, 6), {}));
    const std::string e = InputErrorOf([&] { reader.Read(dir / name, &out); });
    EXPECT_NE(e.find(name + ": image does not decode: corrupt PNG (IHDR's " + std::to_string(w) + "x" +
                     std::to_string(h) + " pixels"),
              std::string::npos)
        << e;
  }
  // Fewer bytes than the rows need, but more than a deflate stream of them could be: the image
  // data is checked too (a 4000 x 4000 16-bit image in 5 kB of a file padded with a text chunk).
  Bytes padding(40000, 'x');
  padding[7] = 0;
  WriteBytes(dir / "idat.png",
             Assemble(Ihdr(4000, 4000, 16, 0, 0), Compress(Bytes(5000, 1), 0), {}, {{"tEXt", padding}}));
  const std::string e = InputErrorOf([&] { reader.Read(dir / "idat.png", &out); });
  EXPECT_NE(
      e.find("idat.png: image does not decode: corrupt PNG (IHDR's 4000x4000 pixels need 32004000 bytes"),
      std::string::npos)
      << e;
}

TEST(PngWriter, EveryCompressionLevelRoundTripsAndBadLevelsAreErrors) {
  const fs::path dir = test::ScratchDir();
  const cv::Mat depth = NoisyDepth(120, 40, 15);
  size_t size_level0 = 0, size_level9 = 0;
  for (int level = -1; level <= 9; ++level) {
    const fs::path p = dir / ("l" + std::to_string(level + 1) + ".png");
    PngWriteOptions o;
    o.compression_level = level;
    WritePng(p, depth, o);
    EXPECT_TRUE(Identical(ReadDepthImage(p), depth)) << level;
    if (level == 0) size_level0 = fs::file_size(p);
    if (level == 9) size_level9 = fs::file_size(p);
  }
  EXPECT_GT(size_level0, size_level9);
  PngWriteOptions bad;
  bad.compression_level = 10;
  EXPECT_NE(InputErrorOf([&] { WritePng(dir / "bad.png", depth, bad); }).find("compression level 10"), std::string::npos);
  EXPECT_FALSE(fs::exists(dir / "bad.png"));
}

// Level 0 of a gray image: stored deflate blocks and every row filtered None, so the file is the
// samples plus a fixed overhead; OpenCV (libpng), an independent reader, decodes it exactly.
TEST(PngWriter, LevelZeroGrayIsStoredUnfilteredAndOpenCvReadsItBack) {
  const fs::path dir = test::ScratchDir();
  // 848 x 480 x 16 bit: more than one 65535-byte stored block, the last one short.
  for (const cv::Mat& image : {NoisyDepth(848, 480, 21), Noise8(301, 77, 1, 22), NoisyDepth(1, 1, 23)}) {
    const fs::path p = dir / "stored.png";
    PngWriteOptions o;
    o.compression_level = 0;
    WritePng(p, image, o);
    const std::size_t bytes_per_sample = image.elemSize1();
    const std::size_t raw = static_cast<std::size_t>(image.rows) * (image.cols * bytes_per_sample + 1);
    const std::size_t blocks = (raw + 65534) / 65535;
    // signature + IHDR chunk + IDAT chunk (zlib header, 5 bytes per block, data, Adler-32) + IEND
    EXPECT_EQ(fs::file_size(p), 8 + 25 + (12 + 2 + 5 * blocks + raw + 4) + 12) << image.cols << "x" << image.rows;
    EXPECT_TRUE(Identical(cv::imread(p.string(), cv::IMREAD_UNCHANGED), image)) << "OpenCV's reading";
    cv::Mat ours;
    PngReader().Read(p, &ours);
    EXPECT_TRUE(Identical(ours, image)) << "PngReader's reading";
  }
  // A colour image at level 0 still goes through OpenCV (and reads back).
  const cv::Mat bgr = Noise8(40, 30, 3, 24);
  PngWriteOptions o;
  o.compression_level = 0;
  WritePng(dir / "bgr.png", bgr, o);
  EXPECT_TRUE(Identical(cv::imread((dir / "bgr.png").string(), cv::IMREAD_UNCHANGED), bgr));
}

}  // namespace
}  // namespace fusion::io
