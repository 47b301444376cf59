#pragma once
// Internal to fusion::io: the PNG that costs least to read.
#include <cstdint>
#include <vector>

#include <opencv2/core/mat.hpp>

namespace fusion::io::internal {

/// A gray image (CV_8UC1 or CV_16UC1) as a PNG whose rows are all filtered None and whose zlib
/// stream is stored (uncompressed) deflate blocks: reading it is a copy, the Adler-32 and, for
/// 16 bits, the byte swap (PngReader's stored path). libpng filters adaptively whenever it is
/// given a level, so OpenCV cannot write this. Any other type: FUSION_CHECK.
std::vector<std::uint8_t> EncodeStoredPng(const cv::Mat& gray);

}  // namespace fusion::io::internal
