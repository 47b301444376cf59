// libFuzzer target: the ROS 1 bag record walker (ros::internal::CheckRos1BagRecords), which
// holds every length, count and offset against the bytes before rosbag reads the file.
#include "fuzz_common.hpp"
#include "ros/bag_internal.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto path = fusion::fuzz::Scratch() / "input.bag";
  fusion::fuzz::WriteBytes(path, data, size);
  fusion::fuzz::ExpectReadOrError([&] { fusion::ros::internal::CheckRos1BagRecords(path); });
  return 0;
}
