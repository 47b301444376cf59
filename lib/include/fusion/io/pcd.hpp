#pragma once
// PCD files through PCL's reader and writer (the only translation unit of io that includes PCL).
#include <filesystem>

#include "fusion/core/types.hpp"

namespace fusion::io {

struct PcdCloud {
  Points3f points;     ///< x y z (metres); NaN points of organized clouds are kept
  int width = 0;       ///< organized clouds: columns; else number of points
  int height = 1;      ///< organized clouds: rows
  bool organized() const { return height > 1; }
};

/// Reads any PCD PCL reads (ascii, binary, binary_compressed; XYZ, XYZRGB, XYZRGBA...).
/// Error (kInvalidInput) naming the file when it is missing or does not parse.
PcdCloud ReadPcd(const std::filesystem::path& path);
/// Writes binary PCD (pcl::PointXYZ) atomically.
void WritePcd(const std::filesystem::path& path, const Points3f& points);

}  // namespace fusion::io
