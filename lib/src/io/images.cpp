#include "fusion/io/images.hpp"

#include <unistd.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <system_error>

#include "fusion/core/error.hpp"

namespace fusion::io {
namespace fs = std::filesystem;

namespace {
cv::Mat Load(const fs::path& path, int flags) {
  std::error_code ec;
  if (!fs::exists(path, ec)) throw InputError(path.string() + ": file is missing");
  cv::Mat m;
  try {
    m = cv::imread(path.string(), flags);
  } catch (const cv::Exception&) {
    m.release();
  }
  if (m.empty()) throw InputError(path.string() + ": image does not decode");
  return m;
}
}  // namespace

cv::Mat ReadGrayImage(const fs::path& path) {
  cv::Mat m = Load(path, cv::IMREAD_UNCHANGED);
  if (m.depth() == CV_16U) m.convertTo(m, CV_8U, 1.0 / 257.0);
  if (m.depth() != CV_8U) throw InputError(path.string() + ": expected an 8-bit image");
  if (m.channels() == 3) cv::cvtColor(m, m, cv::COLOR_BGR2GRAY);
  else if (m.channels() == 4) cv::cvtColor(m, m, cv::COLOR_BGRA2GRAY);
  return m;
}

cv::Mat ReadImage(const fs::path& path) {
  cv::Mat m = Load(path, cv::IMREAD_UNCHANGED);
  if (m.depth() != CV_8U) throw InputError(path.string() + ": expected an 8-bit image");
  if (m.channels() == 4) cv::cvtColor(m, m, cv::COLOR_BGRA2BGR);
  return m;
}

cv::Mat ReadDepthImage(const fs::path& path) {
  cv::Mat m = Load(path, cv::IMREAD_ANYDEPTH | cv::IMREAD_ANYCOLOR);
  if (m.type() != CV_16UC1)
    throw InputError(path.string() + ": expected a 16-bit single-channel depth image");
  return m;
}

void WritePng(const fs::path& path, const cv::Mat& image) {
  std::error_code ec;
  if (!path.parent_path().empty()) fs::create_directories(path.parent_path(), ec);
  // Keep the extension so that OpenCV picks the encoder from the temporary name.
  const fs::path tmp = path.parent_path() / (".tmp-" + std::to_string(::getpid()) + "-" + path.filename().string());
  bool ok = false;
  try {
    ok = cv::imwrite(tmp.string(), image);
  } catch (const cv::Exception&) {
    ok = false;
  }
  if (!ok) {
    fs::remove(tmp, ec);
    throw InputError(path.string() + ": cannot write image");
  }
  fs::rename(tmp, path, ec);
  if (ec) {
    fs::remove(tmp, ec);
    throw InputError(path.string() + ": cannot rename temporary file into place");
  }
}

}  // namespace fusion::io
