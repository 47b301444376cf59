#pragma once
// Image payloads: 8-bit gray/BGR PNG for cameras, 16-bit unsigned PNG for depth.
// Reading a file that is missing or does not decode is an Error (kInvalidInput) naming it.
//
// PNG decoding has a fast path (PngReader): the contract's payloads (non-interlaced 8/16-bit
// gray, 8-bit RGB, no transparency chunk) are parsed here, inflated with libdeflate in one call
// and un-filtered (all five PNG filter types) straight into the cv::Mat, bit-identical to
// cv::imread(IMREAD_UNCHANGED) (tests/io/test_images.cpp checks it). Everything else (palette,
// interlaced, gray+alpha, RGBA, 1/2/4-bit, tRNS, eXIf orientation, other formats such as PGM)
// goes through OpenCV as before. Cost of an 848x480 16-bit depth PNG: bench/io/bench_images.cpp.
#include <opencv2/core/mat.hpp>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <utility>

namespace fusion::io {

/// 8-bit gray image (colour PNGs are converted). CV_8UC1.
cv::Mat ReadGrayImage(const std::filesystem::path& path);
/// 8-bit image as stored: CV_8UC1 or CV_8UC3 (BGR).
cv::Mat ReadImage(const std::filesystem::path& path);
/// 16-bit depth PNG, CV_16UC1; an 8-bit or colour PNG is an Error naming the file.
cv::Mat ReadDepthImage(const std::filesystem::path& path);
/// The width and height a PNG's IHDR states, read from its first 24 bytes (nothing decoded);
/// nullopt when the file is not a readable PNG (the decoder then says why).
std::optional<std::pair<int, int>> PngDimensions(const std::filesystem::path& path);

/// Which decoder produced an image.
enum class PngPath {
  kFast,    ///< this file's PNG parser + libdeflate
  kOpenCv,  ///< cv::imdecode (anything the fast path does not cover)
};

/// A reusable image reader: keeps the file buffer, the inflate buffer and libdeflate's
/// decompressor between calls, so that a stream of frames costs no allocation after the first.
/// Not thread-safe: one reader per thread.
class PngReader {
 public:
  PngReader();
  ~PngReader();
  PngReader(PngReader&&) noexcept;
  PngReader& operator=(PngReader&&) noexcept;
  PngReader(const PngReader&) = delete;
  PngReader& operator=(const PngReader&) = delete;

  /// The image of `path` as stored, as cv::imread(path, IMREAD_UNCHANGED) returns it (16-bit
  /// in host byte order, colour as BGR), into *image; its memory is reused when it already
  /// has the size and type. Error (kInvalidInput) naming the file when it is missing, unreadable,
  /// truncated or corrupt (the message says what is wrong).
  PngPath Read(const std::filesystem::path& path, cv::Mat* image);
  /// The same on bytes in memory; `name` names them in errors.
  PngPath Decode(const std::uint8_t* data, std::size_t size, const std::string& name, cv::Mat* image);
  /// 16-bit single-channel depth, into *depth (as ReadDepthImage; memory reused).
  PngPath ReadDepth(const std::filesystem::path& path, cv::Mat* depth);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// How WritePng compresses. The default is OpenCV's own default (zlib level 1, Z_RLE, the Sub
/// filter): what every writer of the toolkit has always produced.
struct PngWriteOptions {
  /// zlib level 0 (stored) .. 9 (smallest); -1 = OpenCV's default described above. Level 0
  /// writes ~1.5-2x bigger 16-bit depth files but costs almost nothing to write or read: a gray
  /// (8- or 16-bit) image is then written by the toolkit itself with every row unfiltered
  /// (libpng would still filter adaptively, which only costs the reader), any other through OpenCV.
  int compression_level = -1;
};

/// Writes a PNG atomically (temporary name, then rename). Error (kInvalidInput) when it cannot.
void WritePng(const std::filesystem::path& path, const cv::Mat& image, const PngWriteOptions& options = {});

}  // namespace fusion::io
