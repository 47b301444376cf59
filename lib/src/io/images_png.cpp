// PngReader: the fast path for the contract's PNG payloads (see images.hpp).
//
// Why it exists: fusion-project spent 59 % of its time in zlib + libpng decoding the 16-bit depth
// frames. libdeflate inflates the whole IDAT stream in one call into a buffer of the exact size
// (it checks the Adler-32 as zlib does), the un-filtering is written for the byte widths the
// contract uses (1, 2, 3 bytes per pixel), and the 16-bit byte swap is one vectorised pass. A
// stored (zlib level 0) stream is not copied at all: its rows are un-filtered straight from the
// IDAT chunks once the block structure and the Adler-32 check out (anything else: libdeflate).
//
// Equivalence with cv::imread(IMREAD_UNCHANGED) (libpng): the fast path takes only files whose
// decoded pixels libpng delivers unchanged through OpenCV: non-interlaced, bit depth 8 or 16 gray,
// bit depth 8 RGB (returned as BGR), without tRNS (OpenCV would add alpha) or eXIf (OpenCV may
// rotate). Critical chunks are CRC-checked as libpng does; ancillary ones are skipped (libpng
// only warns about their CRC). A file that is a PNG of another kind, or no PNG at all, goes to
// cv::imdecode. A PNG that is broken (truncated, bad CRC, bad deflate data, wrong data length,
// bad filter byte) is an error naming the file and the fault, where libpng would fail too.
#include <libdeflate.h>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <vector>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "fusion/core/error.hpp"
#include "fusion/io/images.hpp"
#include "png_stored.hpp"

namespace fusion::io {
namespace fs = std::filesystem;

namespace {

constexpr std::uint8_t kSignature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
// Deflate expands its input at most about 1032 times (a 258-byte match in 2 bits); zlib adds a
// 6-byte frame. What an IHDR claims is checked against this before anything is allocated.
constexpr double kMaxDeflateRatio = 1032.0;
constexpr double kZlibFrameBytes = 6.0;

std::uint32_t Be32(const std::uint8_t* p) {
  return (std::uint32_t{p[0]} << 24) | (std::uint32_t{p[1]} << 16) | (std::uint32_t{p[2]} << 8) | p[3];
}

bool TypeIs(const std::uint8_t* p, const char* type) { return std::memcmp(p, type, 4) == 0; }

// Un-filters one row in place (PNG spec section 9). `bpp`: bytes per complete pixel (1..3 here);
// `prev`: the previous row, already un-filtered (zeros for the first row).
template <int kBpp>
void UnfilterSub(std::uint8_t* __restrict x, size_t n) {
  size_t i = kBpp;
#if defined(__SSE2__)
  if constexpr (kBpp == 1 || kBpp == 2) {
    // Sub is a running sum per byte lane: a log-step prefix sum over 16 bytes (8 pixels of 16-bit
    // gray), plus the last pixel of the previous block. The depth streams are written with Sub.
    __m128i carry = _mm_setzero_si128();
    size_t b = 0;
    for (; b + 16 <= n; b += 16) {
      __m128i v = _mm_loadu_si128(reinterpret_cast<const __m128i*>(x + b));
      v = _mm_add_epi8(v, _mm_slli_si128(v, kBpp));
      v = _mm_add_epi8(v, _mm_slli_si128(v, 2 * kBpp));
      v = _mm_add_epi8(v, _mm_slli_si128(v, 4 * kBpp));
      if constexpr (kBpp == 1) v = _mm_add_epi8(v, _mm_slli_si128(v, 8));
      v = _mm_add_epi8(v, carry);
      _mm_storeu_si128(reinterpret_cast<__m128i*>(x + b), v);
      if constexpr (kBpp == 2) carry = _mm_shuffle_epi32(_mm_shufflehi_epi16(v, 0xff), 0xff);
      else carry = _mm_set1_epi8(static_cast<char>(x[b + 15]));
    }
    i = std::max<size_t>(b, kBpp);
  }
#endif
  for (; i < n; ++i) x[i] = static_cast<std::uint8_t>(x[i] + x[i - kBpp]);
}

void UnfilterUp(std::uint8_t* __restrict x, const std::uint8_t* __restrict prev, size_t n) {
  for (size_t i = 0; i < n; ++i) x[i] = static_cast<std::uint8_t>(x[i] + prev[i]);
}

// Average and Paeth depend on the pixel just un-filtered: it is kept in registers (a[]) instead
// of being stored and loaded back (a store-to-load round trip on the critical path of each byte).
// n is a multiple of kBpp (whole pixels).
template <int kBpp>
void UnfilterAverage(std::uint8_t* __restrict x, const std::uint8_t* __restrict prev, size_t n) {
  if (n < kBpp) return;
  unsigned a[kBpp];
  for (int j = 0; j < kBpp; ++j) a[j] = x[j] = static_cast<std::uint8_t>(x[j] + (prev[j] >> 1));
  for (size_t i = kBpp; i < n; i += kBpp)
    for (int j = 0; j < kBpp; ++j) a[j] = x[i + j] = static_cast<std::uint8_t>(x[i + j] + ((a[j] + prev[i + j]) >> 1));
}

template <int kBpp>
void UnfilterPaeth(std::uint8_t* __restrict x, const std::uint8_t* __restrict prev, size_t n) {
  if (n < kBpp) return;
  int a[kBpp], c[kBpp];  // left and upper-left of the next pixel
  for (int j = 0; j < kBpp; ++j) {
    a[j] = x[j] = static_cast<std::uint8_t>(x[j] + prev[j]);  // first pixel: a = c = 0, predictor b
    c[j] = prev[j];
  }
  for (size_t i = kBpp; i < n; i += kBpp)
    for (int j = 0; j < kBpp; ++j) {
      // The spec's predictor with p = a + b - c written out: |p - a| = |b - c|, |p - b| = |a - c|,
      // |p - c| = |(a - c) + (b - c)|; ties go to a, then b, then c. Branch-free.
      const int b = prev[i + j];
      const int bc = b - c[j], ac = a[j] - c[j];
      const int pa = std::abs(bc), pb = std::abs(ac), pc = std::abs(ac + bc);
      const int ab = pb < pa ? b : a[j];
      const int pab = pb < pa ? pb : pa;
      const int predictor = pc < pab ? c[j] : ab;
      a[j] = x[i + j] = static_cast<std::uint8_t>(x[i + j] + predictor);
      c[j] = b;
    }
}

template <int kBpp>
bool UnfilterRow(int filter, std::uint8_t* x, const std::uint8_t* prev, size_t n) {
  switch (filter) {
    case 0: return true;
    case 1: UnfilterSub<kBpp>(x, n); return true;
    case 2: UnfilterUp(x, prev, n); return true;
    case 3: UnfilterAverage<kBpp>(x, prev, n); return true;
    case 4: UnfilterPaeth<kBpp>(x, prev, n); return true;
    default: return false;
  }
}

void SwapBytes16(const std::uint8_t* __restrict src, std::uint16_t* __restrict dst, size_t n) {
  // 16-bit loads and shifts: GCC vectorises this with plain SSE2 (the byte-wise form it does not).
  for (size_t i = 0; i < n; ++i) {
    std::uint16_t v;
    std::memcpy(&v, src + 2 * i, 2);
    dst[i] = static_cast<std::uint16_t>((v >> 8) | (v << 8));
  }
}

void RgbToBgr(const std::uint8_t* __restrict src, std::uint8_t* __restrict dst, size_t pixels) {
  for (size_t i = 0; i < pixels; ++i) {
    dst[3 * i] = src[3 * i + 2];
    dst[3 * i + 1] = src[3 * i + 1];
    dst[3 * i + 2] = src[3 * i];
  }
}

using Span = std::pair<const std::uint8_t*, size_t>;

// Reads the zlib stream of a PNG across its IDAT chunks, byte by byte or in runs.
class ChunkStream {
 public:
  explicit ChunkStream(const std::vector<Span>& parts) : parts_(parts) {}
  bool Byte(std::uint8_t* b) {
    Skip();
    if (part_ == parts_.size()) return false;
    *b = parts_[part_].first[offset_++];
    return true;
  }
  // The next n bytes as runs within the chunks, appended to *out.
  bool Take(size_t n, std::vector<Span>* out) {
    while (n > 0) {
      Skip();
      if (part_ == parts_.size()) return false;
      const size_t m = std::min(n, parts_[part_].second - offset_);
      out->emplace_back(parts_[part_].first + offset_, m);
      offset_ += m;
      n -= m;
    }
    return true;
  }
  bool AtEnd() {
    Skip();
    return part_ == parts_.size();
  }

 private:
  void Skip() {
    while (part_ < parts_.size() && offset_ == parts_[part_].second) {
      ++part_;
      offset_ = 0;
    }
  }
  const std::vector<Span>& parts_;
  size_t part_ = 0, offset_ = 0;
};

// A zlib stream of stored (uncompressed) deflate blocks only, as zlib level 0 writes it: the
// filtered rows are then the blocks' payload, read where it lies in the IDAT chunks (no inflate
// copy, no concatenation of the chunks). True only for a well-formed stream: zlib header, every
// block stored with LEN = ~NLEN, exactly `expected` bytes, the Adler-32 right, nothing after it.
// Anything else (compressed blocks, or any fault) is left to libdeflate, which then decides
// exactly as before (the image, or the error naming the fault).
bool StoredPayload(const std::vector<Span>& parts, size_t expected, std::vector<Span>* payload) {
  payload->clear();
  ChunkStream in(parts);
  std::uint8_t cmf = 0, flg = 0;
  if (!in.Byte(&cmf) || !in.Byte(&flg)) return false;
  if ((cmf & 0x0f) != 8 || (cmf >> 4) > 7 || (flg & 0x20) != 0 || ((unsigned{cmf} << 8) | flg) % 31 != 0)
    return false;
  size_t total = 0;
  for (bool final_block = false; !final_block;) {
    std::uint8_t h = 0, l[4];
    if (!in.Byte(&h) || (h >> 1 & 3) != 0) return false;  // BTYPE 00: stored
    final_block = (h & 1) != 0;
    for (std::uint8_t& b : l)
      if (!in.Byte(&b)) return false;
    const unsigned len = l[0] | unsigned{l[1]} << 8, nlen = l[2] | unsigned{l[3]} << 8;
    if (len != (~nlen & 0xffffu)) return false;
    total += len;
    if (total > expected || !in.Take(len, payload)) return false;
  }
  std::uint8_t a[4];
  for (std::uint8_t& b : a)
    if (!in.Byte(&b)) return false;
  if (total != expected || !in.AtEnd()) return false;
  std::uint32_t adler = 1;
  for (const Span& p : *payload) adler = libdeflate_adler32(adler, p.first, p.second);
  return adler == Be32(a);
}

}  // namespace

struct PngReader::Impl {
  libdeflate_decompressor* inflater = nullptr;
  std::vector<std::uint8_t> file;      // the file's bytes
  std::vector<std::uint8_t> idat;      // concatenated IDAT data (when split over chunks)
  std::vector<std::uint8_t> filtered;  // inflated rows: filter byte + row bytes each
  std::vector<std::uint8_t> zeros;     // the row before the first
  std::vector<Span> stored;            // stored (level-0) streams: the payload's runs in the chunks
  std::vector<std::uint8_t> rows[2];   // stored streams: this row and the previous one

  Impl() {
    inflater = libdeflate_alloc_decompressor();
    if (!inflater) throw std::bad_alloc();
  }
  ~Impl() { libdeflate_free_decompressor(inflater); }
  Impl(const Impl&) = delete;
  Impl& operator=(const Impl&) = delete;

  // The fast path; false when this PNG is of a kind it does not cover (the caller uses OpenCV).
  bool DecodeFast(const std::uint8_t* data, size_t size, const std::string& name, cv::Mat* image);
  // The fast path, else cv::imdecode with `opencv_flags`.
  PngPath Decode(const std::uint8_t* data, size_t size, const std::string& name, cv::Mat* image, int opencv_flags);
  PngPath Read(const fs::path& path, cv::Mat* image, int opencv_flags);
};

bool PngReader::Impl::DecodeFast(const std::uint8_t* data, size_t size, const std::string& name, cv::Mat* image) {
  auto corrupt = [&](const std::string& why) { return InputError(name + ": image does not decode: " + why); };
  if (size < 8 || std::memcmp(data, kSignature, 8) != 0) return false;  // not a PNG: OpenCV decides
  size_t pos = 8;
  std::uint32_t width = 0, height = 0;
  int bit_depth = 0, color_type = 0;
  bool have_header = false, have_end = false;
  std::vector<Span> idat_parts;
  bool idat_done = false;  // a chunk came after the IDAT run
  while (!have_end) {
    if (size - pos < 12) throw corrupt("truncated PNG (chunk at byte " + std::to_string(pos) + " is cut off)");
    const std::uint32_t length = Be32(data + pos);
    const std::uint8_t* type = data + pos + 4;
    if (length > 0x7fffffffu) throw corrupt("corrupt PNG (chunk length at byte " + std::to_string(pos) + ")");
    if (size - pos - 12 < length)
      throw corrupt("truncated PNG (chunk '" + std::string(reinterpret_cast<const char*>(type), 4) + "' at byte " +
                    std::to_string(pos) + " runs past the end of the file)");
    const std::uint8_t* body = type + 4;
    const bool critical = (type[0] & 0x20) == 0;
    if (critical) {
      const std::uint32_t crc = static_cast<std::uint32_t>(libdeflate_crc32(0, type, length + 4));
      if (crc != Be32(body + length))
        throw corrupt("corrupt PNG (CRC of chunk '" + std::string(reinterpret_cast<const char*>(type), 4) +
                      "' at byte " + std::to_string(pos) + ")");
    }
    if (!have_header) {
      if (!TypeIs(type, "IHDR") || length != 13) throw corrupt("corrupt PNG (the first chunk is not IHDR)");
      width = Be32(body);
      height = Be32(body + 4);
      bit_depth = body[8];
      color_type = body[9];
      const int compression = body[10], filter = body[11], interlace = body[12];
      if (width == 0 || height == 0 || width > 0x7fffffffu || height > 0x7fffffffu) return false;
      // At one bit a pixel at the least (and a filter byte a row) the rows cannot be inflated
      // from fewer bytes than the whole file: refused before this reader or OpenCV's allocates.
      const double min_filtered_bytes = static_cast<double>(height) * (std::ceil(width / 8.0) + 1.0);
      if (min_filtered_bytes > kMaxDeflateRatio * static_cast<double>(size))
        throw corrupt("corrupt PNG (IHDR's " + std::to_string(width) + "x" + std::to_string(height) +
                      " pixels cannot be held by a file of " + std::to_string(size) + " bytes)");
      if (compression != 0 || filter != 0 || interlace != 0) return false;
      const bool gray = color_type == 0 && (bit_depth == 8 || bit_depth == 16);
      const bool rgb = color_type == 2 && bit_depth == 8;
      if (!gray && !rgb) return false;
      have_header = true;
    } else if (TypeIs(type, "IDAT")) {
      if (idat_done) throw corrupt("corrupt PNG (IDAT chunks are not consecutive)");
      idat_parts.emplace_back(body, length);
    } else {
      if (!idat_parts.empty()) idat_done = true;
      if (TypeIs(type, "IEND")) {
        have_end = true;
      } else if (TypeIs(type, "tRNS") || TypeIs(type, "eXIf")) {
        return false;  // OpenCV adds alpha / may rotate: its business
      } else if (critical && !(TypeIs(type, "PLTE") && color_type == 2)) {
        return false;  // unknown critical chunk (or PLTE in gray): let libpng judge
      }
    }
    pos += 12 + size_t{length};
  }
  if (idat_parts.empty()) throw corrupt("corrupt PNG (no IDAT chunk)");

  const int channels = color_type == 2 ? 3 : 1;
  const size_t bpp = static_cast<size_t>(channels) * (bit_depth / 8);
  const size_t row_bytes = bpp * width;
  const size_t expected = (row_bytes + 1) * height;
  std::size_t idat_bytes = 0;
  for (const auto& p : idat_parts) idat_bytes += p.second;
  if (static_cast<double>(expected) > kMaxDeflateRatio * (static_cast<double>(idat_bytes) - kZlibFrameBytes))
    throw corrupt("corrupt PNG (IHDR's " + std::to_string(width) + "x" + std::to_string(height) +
                  " pixels need " + std::to_string(expected) + " bytes of rows, more than " +
                  std::to_string(idat_bytes) + " bytes of image data can inflate to)");

  // The filtered rows: read in place from a stored stream, else inflated into `filtered`.
  const bool is_stored = StoredPayload(idat_parts, expected, &stored);
  if (!is_stored) {
    const std::uint8_t* zdata = idat_parts[0].first;
    size_t zsize = idat_parts[0].second;
    if (idat_parts.size() > 1) {
      size_t total = 0;
      for (const auto& p : idat_parts) total += p.second;
      idat.resize(total);
      size_t o = 0;
      for (const auto& p : idat_parts) {
        std::memcpy(idat.data() + o, p.first, p.second);
        o += p.second;
      }
      zdata = idat.data();
      zsize = total;
    }
    filtered.resize(expected);
    const libdeflate_result r = libdeflate_zlib_decompress(inflater, zdata, zsize, filtered.data(), expected, nullptr);
    if (r == LIBDEFLATE_INSUFFICIENT_SPACE) return false;  // more data than the image needs: libpng's call
    if (r == LIBDEFLATE_SHORT_OUTPUT)
      throw corrupt("truncated image data (less than the " + std::to_string(width) + "x" + std::to_string(height) +
                    " pixels of IHDR)");
    if (r != LIBDEFLATE_SUCCESS) throw corrupt("corrupt compressed image data (deflate/zlib stream)");
  } else {
    for (auto& r : rows) r.resize(row_bytes + 1);
  }
  size_t run = 0, run_offset = 0;  // stored streams: where the next row starts
  auto next_row = [&](size_t v) -> std::uint8_t* {
    if (!is_stored) return filtered.data() + v * (row_bytes + 1);
    std::uint8_t* row = rows[v & 1].data();
    for (size_t got = 0; got < row_bytes + 1;) {
      if (run_offset == stored[run].second) {
        ++run;
        run_offset = 0;
        continue;
      }
      const size_t m = std::min(row_bytes + 1 - got, stored[run].second - run_offset);
      std::memcpy(row + got, stored[run].first + run_offset, m);
      got += m;
      run_offset += m;
    }
    return row;
  };

  const int cv_type = bit_depth == 16 ? CV_16UC1 : (channels == 3 ? CV_8UC3 : CV_8UC1);
  image->create(static_cast<int>(height), static_cast<int>(width), cv_type);
  zeros.assign(row_bytes, 0);
  const std::uint8_t* prev = zeros.data();
  for (size_t v = 0; v < height; ++v) {
    std::uint8_t* row = next_row(v);
    const int filter = row[0];
    std::uint8_t* x = row + 1;
    bool ok = false;
    switch (bpp) {
      case 1: ok = UnfilterRow<1>(filter, x, prev, row_bytes); break;
      case 2: ok = UnfilterRow<2>(filter, x, prev, row_bytes); break;
      case 3: ok = UnfilterRow<3>(filter, x, prev, row_bytes); break;
      default: FUSION_CHECK(false, "PngReader: unexpected bytes per pixel");
    }
    if (!ok) throw corrupt("corrupt PNG (row " + std::to_string(v) + " has filter type " + std::to_string(filter) + ")");
    std::uint8_t* dst = image->ptr<std::uint8_t>(static_cast<int>(v));
    if (bit_depth == 16) SwapBytes16(x, reinterpret_cast<std::uint16_t*>(dst), width);
    else if (channels == 3) RgbToBgr(x, dst, width);
    else std::memcpy(dst, x, row_bytes);
    prev = x;
  }
  return true;
}

std::optional<std::pair<int, int>> PngDimensions(const fs::path& path) {
  std::uint8_t head[24];
  std::ifstream in(path, std::ios::binary);
  if (!in.read(reinterpret_cast<char*>(head), sizeof head)) return std::nullopt;
  if (std::memcmp(head, kSignature, 8) != 0 || !TypeIs(head + 12, "IHDR")) return std::nullopt;
  const std::uint32_t w = Be32(head + 16), h = Be32(head + 20);
  if (w == 0 || h == 0 || w > 0x7fffffffu || h > 0x7fffffffu) return std::nullopt;
  return std::pair<int, int>{static_cast<int>(w), static_cast<int>(h)};
}

PngReader::PngReader() : impl_(std::make_unique<Impl>()) {}
PngReader::~PngReader() = default;
PngReader::PngReader(PngReader&&) noexcept = default;
PngReader& PngReader::operator=(PngReader&&) noexcept = default;

PngPath PngReader::Impl::Decode(const std::uint8_t* data, size_t size, const std::string& name, cv::Mat* image,
                                int opencv_flags) {
  FUSION_CHECK(image != nullptr, "PngReader: null image");
  if (DecodeFast(data, size, name, image)) return PngPath::kFast;
  // Only PNG and PNM (map_server's PGM) reach OpenCV: given other bytes, imdecode tries every
  // decoder it has, and JPEG 2000's, libjpeg and the header readers print on stderr
  // ("OpenJPEG2000: JP2H box missing", "imdecode_(''): can't read header") before failing.
  const bool png = size >= 8 && std::memcmp(data, kSignature, 8) == 0;
  const bool pnm = size >= 2 && data[0] == 'P' && data[1] >= '1' && data[1] <= '6';
  if (!png && !pnm) throw InputError(name + ": image does not decode: not a PNG (nor a PGM)");
  cv::Mat m;
  try {
    m = cv::imdecode(cv::_InputArray(data, static_cast<int>(size)), opencv_flags);
  } catch (const cv::Exception&) {
    m.release();
  }
  if (m.empty()) throw InputError(name + ": image does not decode");
  *image = m;
  return PngPath::kOpenCv;
}

PngPath PngReader::Impl::Read(const fs::path& path, cv::Mat* image, int opencv_flags) {
  const std::string name = path.string();
  const int fd = ::open(name.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) {
    if (errno == ENOENT || errno == ENOTDIR) throw InputError(name + ": file is missing");
    throw InputError(name + ": cannot open file (" + std::strerror(errno) + ")");
  }
  struct stat st {};
  bool ok = ::fstat(fd, &st) == 0 && S_ISREG(st.st_mode);
  size_t got = 0;
  if (ok) {
    file.resize(static_cast<size_t>(st.st_size));
    while (got < file.size()) {
      const ssize_t n = ::read(fd, file.data() + got, file.size() - got);
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) break;
      got += static_cast<size_t>(n);
    }
    ok = got == file.size();
  }
  ::close(fd);
  if (!ok) throw InputError(name + ": cannot read file");
  return Decode(file.data(), file.size(), name, image, opencv_flags);
}

PngPath PngReader::Decode(const std::uint8_t* data, size_t size, const std::string& name, cv::Mat* image) {
  return impl_->Decode(data, size, name, image, cv::IMREAD_UNCHANGED);
}

PngPath PngReader::Read(const fs::path& path, cv::Mat* image) {
  return impl_->Read(path, image, cv::IMREAD_UNCHANGED);
}

PngPath PngReader::ReadDepth(const fs::path& path, cv::Mat* depth) {
  // OpenCV's flags of the depth reader before the fast path existed (ANYCOLOR: EXIF orientation
  // applies), so that files outside the fast path decode exactly as they always did.
  const PngPath p = impl_->Read(path, depth, cv::IMREAD_ANYDEPTH | cv::IMREAD_ANYCOLOR);
  if (depth->type() != CV_16UC1)
    throw InputError(path.string() + ": expected a 16-bit single-channel depth image");
  return p;
}

namespace internal {

namespace {
void PutBe32(std::vector<std::uint8_t>* b, std::uint32_t v) {
  for (int shift = 24; shift >= 0; shift -= 8) b->push_back(static_cast<std::uint8_t>(v >> shift));
}
// A chunk: length, type, body, and the CRC-32 of type and body.
void PutChunk(std::vector<std::uint8_t>* png, const char* type, const std::vector<std::uint8_t>& body) {
  PutBe32(png, static_cast<std::uint32_t>(body.size()));
  const std::size_t start = png->size();
  png->insert(png->end(), type, type + 4);
  png->insert(png->end(), body.begin(), body.end());
  PutBe32(png, static_cast<std::uint32_t>(libdeflate_crc32(0, png->data() + start, png->size() - start)));
}
}  // namespace

std::vector<std::uint8_t> EncodeStoredPng(const cv::Mat& gray) {
  FUSION_CHECK(gray.type() == CV_8UC1 || gray.type() == CV_16UC1, "EncodeStoredPng: a gray 8- or 16-bit image");
  const bool wide = gray.type() == CV_16UC1;
  const std::size_t row_bytes = static_cast<std::size_t>(gray.cols) * (wide ? 2 : 1);
  // The filtered image: per row the filter byte (0, None) and the samples, 16-bit big-endian.
  std::vector<std::uint8_t> raw(static_cast<std::size_t>(gray.rows) * (row_bytes + 1));
  for (int v = 0; v < gray.rows; ++v) {
    std::uint8_t* out = raw.data() + static_cast<std::size_t>(v) * (row_bytes + 1);
    *out++ = 0;
    if (wide) {
      const std::uint16_t* row = gray.ptr<std::uint16_t>(v);
      for (int u = 0; u < gray.cols; ++u) {
        out[2 * u] = static_cast<std::uint8_t>(row[u] >> 8);
        out[2 * u + 1] = static_cast<std::uint8_t>(row[u] & 0xff);
      }
    } else {
      std::memcpy(out, gray.ptr<std::uint8_t>(v), row_bytes);
    }
  }
  // zlib: header (deflate, 32 K window, no dictionary, "fastest"), stored blocks of at most
  // 65535 bytes, Adler-32 of the data.
  constexpr std::size_t kBlock = 65535;
  std::vector<std::uint8_t> z = {0x78, 0x01};
  z.reserve(raw.size() + raw.size() / kBlock * 5 + 16);
  std::size_t offset = 0;
  do {
    const std::size_t n = std::min(kBlock, raw.size() - offset);
    z.push_back(offset + n == raw.size() ? 1 : 0);  // BFINAL on the last block, BTYPE 00 (stored)
    z.push_back(static_cast<std::uint8_t>(n & 0xff));
    z.push_back(static_cast<std::uint8_t>(n >> 8));
    z.push_back(static_cast<std::uint8_t>(~n & 0xff));
    z.push_back(static_cast<std::uint8_t>((~n >> 8) & 0xff));
    z.insert(z.end(), raw.begin() + static_cast<std::ptrdiff_t>(offset),
             raw.begin() + static_cast<std::ptrdiff_t>(offset + n));
    offset += n;
  } while (offset < raw.size());
  PutBe32(&z, static_cast<std::uint32_t>(libdeflate_adler32(1, raw.data(), raw.size())));

  std::vector<std::uint8_t> ihdr;
  PutBe32(&ihdr, static_cast<std::uint32_t>(gray.cols));
  PutBe32(&ihdr, static_cast<std::uint32_t>(gray.rows));
  ihdr.insert(ihdr.end(), {static_cast<std::uint8_t>(wide ? 16 : 8), 0, 0, 0, 0});  // gray, no interlace
  std::vector<std::uint8_t> png = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  png.reserve(z.size() + 64);
  PutChunk(&png, "IHDR", ihdr);
  PutChunk(&png, "IDAT", z);
  PutChunk(&png, "IEND", {});
  return png;
}

}  // namespace internal

}  // namespace fusion::io
