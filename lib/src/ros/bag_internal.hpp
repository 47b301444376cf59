#pragma once
// Private helpers shared by bag import and export.
#include <rosbag/bag.h>

#include <filesystem>
#include <string>

namespace fusion::ros::internal {

/// Opens a bag for reading; rosbag's exceptions become Errors (kInvalidInput) naming the bag
/// and saying whether it is unindexed or truncated, and what `rosbag reindex` would do.
void OpenBagForReading(const std::filesystem::path& path, rosbag::Bag* bag);

/// The message of an Error for an exception thrown while reading messages of a bag.
std::string BagReadFailure(const std::filesystem::path& path, const std::string& what);

}  // namespace fusion::ros::internal
