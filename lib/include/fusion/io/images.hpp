#pragma once
// Image payloads: 8-bit gray/BGR PNG for cameras, 16-bit unsigned PNG for depth.
// Reading a file that is missing or does not decode is an Error (kInvalidInput) naming it.
#include <opencv2/core/mat.hpp>
#include <filesystem>

namespace fusion::io {

/// 8-bit gray image (colour PNGs are converted). CV_8UC1.
cv::Mat ReadGrayImage(const std::filesystem::path& path);
/// 8-bit image as stored: CV_8UC1 or CV_8UC3 (BGR).
cv::Mat ReadImage(const std::filesystem::path& path);
/// 16-bit depth PNG, CV_16UC1; an 8-bit or colour PNG is an Error naming the file.
cv::Mat ReadDepthImage(const std::filesystem::path& path);

/// Writes a PNG atomically (temporary name, then rename). Error (kInvalidInput) when it cannot.
void WritePng(const std::filesystem::path& path, const cv::Mat& image);

}  // namespace fusion::io
