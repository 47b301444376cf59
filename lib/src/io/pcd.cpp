// The only translation unit of the library proper that includes PCL headers.
#include "fusion/io/pcd.hpp"

#include <pcl/io/pcd_io.h>
#include <pcl/point_types.h>
#include <pcl/PCLPointCloud2.h>
#include <pcl/conversions.h>
#include <unistd.h>

#include <system_error>

#include "fusion/core/error.hpp"

namespace fusion::io {
namespace fs = std::filesystem;

PcdCloud ReadPcd(const fs::path& path) {
  std::error_code ec;
  if (!fs::exists(path, ec)) throw InputError(path.string() + ": file is missing");
  pcl::PCLPointCloud2 blob;
  pcl::PCDReader reader;
  if (reader.read(path.string(), blob) < 0) throw InputError(path.string() + ": not a readable PCD file");
  int xyz = 0;
  for (const auto& f : blob.fields) xyz += f.name == "x" || f.name == "y" || f.name == "z";
  if (xyz != 3) throw InputError(path.string() + ": PCD has no x, y, z fields");
  if (blob.data.size() < static_cast<size_t>(blob.width) * blob.height * blob.point_step)
    throw InputError(path.string() + ": PCD data is shorter than its header says");
  pcl::PointCloud<pcl::PointXYZ> cloud;
  pcl::fromPCLPointCloud2(blob, cloud);
  PcdCloud out;
  out.width = static_cast<int>(cloud.width);
  out.height = static_cast<int>(cloud.height);
  out.points.reserve(cloud.size());
  for (const auto& p : cloud.points) out.points.emplace_back(p.x, p.y, p.z);
  return out;
}

void WritePcd(const fs::path& path, const Points3f& points) {
  pcl::PointCloud<pcl::PointXYZ> cloud;
  cloud.resize(points.size());
  for (size_t i = 0; i < points.size(); ++i) cloud.points[i] = pcl::PointXYZ(points[i].x(), points[i].y(), points[i].z());
  cloud.width = static_cast<uint32_t>(points.size());
  cloud.height = 1;
  cloud.is_dense = false;
  std::error_code ec;
  if (!path.parent_path().empty()) fs::create_directories(path.parent_path(), ec);
  const fs::path tmp = path.parent_path() / (".tmp-" + std::to_string(::getpid()) + "-" + path.filename().string());
  pcl::PCDWriter writer;
  if (writer.writeBinary(tmp.string(), cloud) < 0) {
    fs::remove(tmp, ec);
    throw InputError(path.string() + ": cannot write PCD file");
  }
  fs::rename(tmp, path, ec);
  if (ec) throw InputError(path.string() + ": cannot rename temporary file into place");
}

}  // namespace fusion::io
