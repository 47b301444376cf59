// Rewrites PNG files in place at another zlib level (io::PngWriteOptions::compression_level), to
// measure what the level of a log's depth payloads costs fusion-project (bench/README.md):
//   cp -r LOG LOG0 && find LOG0 -name '*.png' | xargs build-project/bin/png_level 0
// LEVEL "stored-none" writes 16-bit gray images as the cheapest PNG to decode: filter None on
// every row and stored (uncompressed) deflate blocks, which io::WritePng cannot write (OpenCV's
// libpng encoder filters adaptively, mostly Up/Sub/Paeth, whenever a level is given). The files
// are as large as level 0's; decoding them is a copy, the Adler-32 and the byte swap.
#include <array>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

#include "fusion/core/error.hpp"
#include "fusion/io/cli.hpp"
#include "fusion/io/images.hpp"

namespace {

using Bytes = std::vector<std::uint8_t>;

void PutBe32(Bytes* b, std::uint32_t v) {
  for (int s = 24; s >= 0; s -= 8) b->push_back(static_cast<std::uint8_t>(v >> s));
}

std::uint32_t Crc32(const std::uint8_t* p, size_t n) {  // PNG's CRC (ISO 3309), table-driven
  static const std::array<std::uint32_t, 256> table = [] {
    std::array<std::uint32_t, 256> t{};
    for (std::uint32_t i = 0; i < 256; ++i) {
      std::uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xedb88320u ^ (c >> 1) : c >> 1;
      t[i] = c;
    }
    return t;
  }();
  std::uint32_t c = 0xffffffffu;
  for (size_t i = 0; i < n; ++i) c = table[(c ^ p[i]) & 0xff] ^ (c >> 8);
  return c ^ 0xffffffffu;
}

void PutChunk(Bytes* png, const char* type, const Bytes& body) {
  PutBe32(png, static_cast<std::uint32_t>(body.size()));
  const size_t start = png->size();
  png->insert(png->end(), type, type + 4);
  png->insert(png->end(), body.begin(), body.end());
  PutBe32(png, Crc32(png->data() + start, png->size() - start));
}

// A 16-bit gray image as PNG: filter None, zlib stream of stored blocks.
Bytes EncodeStoredNone(const cv::Mat& image) {
  if (image.type() != CV_16UC1) throw fusion::InputError("stored-none: only 16-bit gray images");
  Bytes raw;
  raw.reserve(static_cast<size_t>(image.rows) * (2 * image.cols + 1));
  for (int v = 0; v < image.rows; ++v) {
    raw.push_back(0);  // filter None
    const std::uint16_t* row = image.ptr<std::uint16_t>(v);
    for (int u = 0; u < image.cols; ++u) {
      raw.push_back(static_cast<std::uint8_t>(row[u] >> 8));
      raw.push_back(static_cast<std::uint8_t>(row[u] & 0xff));
    }
  }
  Bytes z = {0x78, 0x01};
  for (size_t o = 0; o < raw.size() || o == 0; o += 65535) {
    const size_t n = std::min<size_t>(65535, raw.size() - o);
    z.push_back(o + n == raw.size() ? 1 : 0);  // BFINAL, BTYPE 00
    z.push_back(static_cast<std::uint8_t>(n & 0xff));
    z.push_back(static_cast<std::uint8_t>(n >> 8));
    z.push_back(static_cast<std::uint8_t>(~n & 0xff));
    z.push_back(static_cast<std::uint8_t>((~n >> 8) & 0xff));
    z.insert(z.end(), raw.begin() + static_cast<std::ptrdiff_t>(o), raw.begin() + static_cast<std::ptrdiff_t>(o + n));
  }
  std::uint32_t a = 1, b = 0;  // Adler-32
  for (std::uint8_t c : raw) {
    a = (a + c) % 65521;
    b = (b + a) % 65521;
  }
  PutBe32(&z, (b << 16) | a);
  Bytes ihdr;
  PutBe32(&ihdr, static_cast<std::uint32_t>(image.cols));
  PutBe32(&ihdr, static_cast<std::uint32_t>(image.rows));
  ihdr.insert(ihdr.end(), {16, 0, 0, 0, 0});
  Bytes png = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  PutChunk(&png, "IHDR", ihdr);
  PutChunk(&png, "IDAT", z);
  PutChunk(&png, "IEND", {});
  return png;
}

void WriteAtomically(const std::filesystem::path& path, const Bytes& bytes) {
  const std::filesystem::path tmp = path.parent_path() / (".tmp-png_level-" + path.filename().string());
  {
    std::ofstream f(tmp, std::ios::binary);
    f.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
    if (!f) throw fusion::InputError(path.string() + ": cannot write");
  }
  std::filesystem::rename(tmp, path);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::cerr << "usage: png_level LEVEL FILE.png...  (LEVEL: -1 = OpenCV's default, 0..9, or stored-none)\n";
    return 2;
  }
  return fusion::io::RunTool("png_level", [&] {
    const std::string level = argv[1];
    fusion::io::PngWriteOptions options;
    if (level != "stored-none") options.compression_level = std::atoi(argv[1]);
    fusion::io::PngReader reader;
    cv::Mat image;
    for (int i = 2; i < argc; ++i) {
      reader.Read(argv[i], &image);
      if (level == "stored-none")
        WriteAtomically(argv[i], EncodeStoredNone(image));
      else
        fusion::io::WritePng(argv[i], image, options);
    }
    return 0;
  });
}
