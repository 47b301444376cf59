#pragma once
// A ROS 2 bag, read without ROS: a rosbag2 directory (metadata.yaml and its .mcap or .db3 files,
// split bags included), its metadata.yaml, a bare .mcap file or a bare .db3 file.
//
// SQLite (.db3, rosbag2's storage before Iron): tables `topics` (id, name, type,
// serialization_format, offered_qos_profiles) and `messages` (id, topic_id, timestamp, data);
// the optional `message_definitions` table (Iron and later) gives the schemas. MCAP: see mcap.hpp.
//
// Messages of all files are handed out in receive-time order (file order among equal times).
// Errors (kInvalidInput) name the file and, for MCAP, the record offset.
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

namespace fusion::rosbag2 {

struct BagTopic {
  std::string name;
  std::string type;                  ///< ROS 2 spelling, e.g. "sensor_msgs/msg/Image"
  std::string serialization_format;  ///< "cdr" for every ROS 2 middleware
  std::string schema_encoding;       ///< "ros2msg", "ros2idl", ... ("" when the bag stores none)
  std::string schema_data;           ///< the definition ("" when the bag stores none)
  std::string offered_qos_profiles;  ///< rosbag2's YAML ("" when none)
  std::string where;                 ///< "file: channel record at offset N" / "file: topics row id N"
  std::uint64_t messages = 0;
};

struct BagMessageRef {
  std::uint64_t time_ns = 0;  ///< receive (log) time
  std::uint32_t topic = 0;    ///< index into Bag::topics()
  std::uint32_t file = 0;
  std::uint64_t key = 0;      ///< the storage's handle (MCAP: message index; SQLite: row id)
};

class Bag {
 public:
  /// Opens a directory with metadata.yaml, a metadata.yaml, an .mcap or a .db3 file (recognised
  /// by their first bytes). Errors (kInvalidInput) name the file.
  static std::unique_ptr<Bag> Open(const std::filesystem::path& path);
  /// True when `path` looks like a ROS 2 bag: a directory with metadata.yaml, a metadata.yaml, or
  /// a file that starts with MCAP's or SQLite's magic bytes or is named *.mcap / *.db3.
  static bool Recognises(const std::filesystem::path& path);
  virtual ~Bag() = default;

  virtual const std::filesystem::path& path() const = 0;
  /// Topics in the order of the files (a topic of several files once).
  virtual const std::vector<BagTopic>& topics() const = 0;
  /// Every message, sorted by time.
  virtual const std::vector<BagMessageRef>& messages() const = 0;
  /// The serialized message (valid until the next call). Errors as Open.
  virtual std::string_view Payload(const BagMessageRef& ref) = 0;
  /// "file: ..." naming where a message is stored, for error messages.
  virtual std::string Where(const BagMessageRef& ref) const = 0;
  /// Things that did not stop the reading (a truncated MCAP file), one line each.
  virtual const std::vector<std::string>& warnings() const = 0;
};

}  // namespace fusion::rosbag2
