#include "fusion/io/images.hpp"

#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <system_error>
#include <vector>

#include "fusion/core/error.hpp"
#include "png_stored.hpp"

namespace fusion::io {
namespace fs = std::filesystem;

cv::Mat ReadGrayImage(const fs::path& path) {
  cv::Mat m;
  PngReader().Read(path, &m);
  if (m.depth() == CV_16U) m.convertTo(m, CV_8U, 1.0 / 257.0);
  if (m.depth() != CV_8U) throw InputError(path.string() + ": expected an 8-bit image");
  if (m.channels() == 3) cv::cvtColor(m, m, cv::COLOR_BGR2GRAY);
  else if (m.channels() == 4) cv::cvtColor(m, m, cv::COLOR_BGRA2GRAY);
  return m;
}

cv::Mat ReadImage(const fs::path& path) {
  cv::Mat m;
  PngReader().Read(path, &m);
  if (m.depth() != CV_8U) throw InputError(path.string() + ": expected an 8-bit image");
  if (m.channels() == 4) cv::cvtColor(m, m, cv::COLOR_BGRA2BGR);
  return m;
}

cv::Mat ReadDepthImage(const fs::path& path) {
  cv::Mat m;
  PngReader().ReadDepth(path, &m);
  return m;
}

void WritePng(const fs::path& path, const cv::Mat& image, const PngWriteOptions& options) {
  if (options.compression_level < -1 || options.compression_level > 9)
    throw InputError(path.string() + ": PNG compression level " + std::to_string(options.compression_level) +
                     " is outside -1..9");
  std::error_code ec;
  if (!path.parent_path().empty()) fs::create_directories(path.parent_path(), ec);
  // Keep the extension so that OpenCV picks the encoder from the temporary name.
  const fs::path tmp =
      path.parent_path() / (".tmp-" + std::to_string(::getpid()) + "-" + path.filename().string());
  const bool stored_gray = options.compression_level == 0 && path.extension() == ".png" &&
                           (image.type() == CV_8UC1 || image.type() == CV_16UC1) && !image.empty();
  // Encoded in memory, then written here: the encoder never meets the file system (libpng's own
  // "Write Error" line on a full disk), and a failed write says why.
  std::vector<std::uint8_t> bytes;
  if (stored_gray) {
    // Level 0 of a gray image: rows unfiltered too (filtering buys nothing without compression
    // and costs every reader).
    bytes = internal::EncodeStoredPng(image);
  } else {
    std::vector<int> params;
    if (options.compression_level >= 0) params = {cv::IMWRITE_PNG_COMPRESSION, options.compression_level};
    bool encoded = false;
    try {
      encoded = cv::imencode(path.extension().string(), image, bytes, params);
    } catch (const cv::Exception&) {
      encoded = false;
    }
    if (!encoded)
      throw InputError(path.string() + ": cannot encode the image as " + path.extension().string());
  }
  errno = 0;
  std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
  f.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  f.close();
  if (!f) {
    const int err = errno;
    fs::remove(tmp, ec);
    throw InputError(path.string() + ": cannot write image" +
                     (err != 0 ? std::string(" (") + std::strerror(err) + ")" : ""));
  }
  fs::rename(tmp, path, ec);
  if (ec) {
    fs::remove(tmp, ec);
    throw InputError(path.string() + ": cannot rename temporary file into place");
  }
}

}  // namespace fusion::io
