#pragma once
// Private helpers shared by bag import and export. rosbag::Bag only declared: the record walker
// (bag_records.cpp) builds without the ROS headers, for its libFuzzer target (tests/fuzz/).
#include <filesystem>
#include <string>

namespace rosbag {
class Bag;
}

namespace fusion::ros::internal {

/// Opens a bag for reading; rosbag's exceptions become Errors (kInvalidInput) naming the bag
/// and saying whether it is unindexed or truncated, and what `rosbag reindex` would do.
void OpenBagForReading(const std::filesystem::path& path, rosbag::Bag* bag);

/// Walks the records of a ROS 1 bag (format 2.0) and checks every header and data length, index
/// count, chunk size and index offset against the bytes the file or chunk holds, so that rosbag
/// never allocates what a corrupt length claims. Error (kInvalidInput) naming the file and the
/// record's byte offset. Files that are not v2.0, unindexed or cut before their index are left to
/// rosbag, which says which (bag_records.cpp).
void CheckRos1BagRecords(const std::filesystem::path& path);

/// The message of an Error for an exception thrown while reading messages of a bag.
std::string BagReadFailure(const std::filesystem::path& path, const std::string& what);

}  // namespace fusion::ros::internal
