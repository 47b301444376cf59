#pragma once
// Where the import reads messages from: a ROS 1 bag (rosbag storage) or a ROS 2 bag (MCAP or
// SQLite, fusion::rosbag2, CDR decoded into the same ROS 1 message structs). ImportBag and
// InspectBag iterate a MessageView as they would a rosbag::View; BagMessage has the members of
// rosbag::MessageInstance that they use, so the conversions are one code path for both.
#include <rosbag/bag.h>
#include <rosbag/view.h>

#include <boost/make_shared.hpp>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "fusion/core/error.hpp"
#include "fusion/core/time.hpp"
#include "fusion/ros/bag_import.hpp"
#include "fusion/rosbag2/bag.hpp"
#include "ros/ros1_walk.hpp"
#include "ros/ros2_cdr.hpp"

namespace fusion::ros::internal {

class BagMessage {
 public:
  const std::string& getTopic() const { return *topic_; }
  /// ROS 1 spelling ("sensor_msgs/Image") for both kinds of bag.
  const std::string& getDataType() const { return *datatype_; }
  /// The time the recorder received the message.
  ::ros::Time getTime() const { return time_; }
  /// The message as a ROS 1 struct, or null when the topic carries another type. ROS 2 bags:
  /// CDR decoded; Error (kInvalidInput) naming the file, record and topic when it does not decode.
  template <class M>
  boost::shared_ptr<M> instantiate() const {
    if (ros1_) {
      if (!ros1_->isType<M>()) return nullptr;
      // The record's bytes, read once: their counts checked before roscpp sizes vectors from
      // them, then deserialised from this buffer (not read from the bag a second time).
      std::vector<std::uint8_t> bytes(ros1_->size());
      ::ros::serialization::OStream out(bytes.data(), static_cast<std::uint32_t>(bytes.size()));
      ros1_->write(out);
      char stamp[32];
      std::snprintf(stamp, sizeof stamp, "%u.%09u", time_.sec, time_.nsec);
      CheckRos1Message<M>(bytes, *bag_ + ": topic " + *topic_ + " at " + stamp + " s");
      auto msg = boost::make_shared<M>();
      ::ros::serialization::IStream in(bytes.data(), static_cast<std::uint32_t>(bytes.size()));
      ::ros::serialization::deserialize(in, *msg);
      return msg;
    }
    if (*datatype_ != ::ros::message_traits::datatype<M>()) return nullptr;
    auto msg = boost::make_shared<M>();
    DecodeCdr(ros2_->Payload(*ref_), ros2_->Where(*ref_) + " (topic " + *topic_ + ")", msg.get());
    return msg;
  }

 private:
  friend class Ros1Cursor;
  friend class Ros2Cursor;
  const std::string* topic_ = nullptr;
  const std::string* datatype_ = nullptr;
  const std::string* bag_ = nullptr;  // the bag file, for messages (ROS 1)
  ::ros::Time time_;
  const rosbag::MessageInstance* ros1_ = nullptr;
  rosbag2::Bag* ros2_ = nullptr;
  const rosbag2::BagMessageRef* ref_ = nullptr;
};

class MessageCursor {
 public:
  virtual ~MessageCursor() = default;
  /// The next message, or null at the end.
  virtual const BagMessage* Next() = 0;
};

/// The messages of some topics in receive-time order.
class MessageView {
 public:
  MessageView(std::unique_ptr<MessageCursor> cursor, std::size_t size, ::ros::Time begin, ::ros::Time end)
      : cursor_(std::move(cursor)), size_(size), begin_(begin), end_(end) {}
  struct iterator {
    MessageCursor* cursor;
    const BagMessage* message;
    const BagMessage& operator*() const { return *message; }
    iterator& operator++() {
      message = cursor->Next();
      return *this;
    }
    bool operator!=(const iterator& o) const { return message != o.message; }
  };
  /// Single pass: begin() starts reading.
  iterator begin() { return {cursor_.get(), cursor_->Next()}; }
  iterator end() { return {nullptr, nullptr}; }
  std::size_t size() const { return size_; }
  ::ros::Time getBeginTime() const { return begin_; }
  ::ros::Time getEndTime() const { return end_; }

 private:
  std::unique_ptr<MessageCursor> cursor_;
  std::size_t size_;
  ::ros::Time begin_, end_;
};

class BagSource {
 public:
  virtual ~BagSource() = default;
  /// Topics sorted by name, with their ROS 1 type names and message counts.
  virtual std::vector<BagTopic> Topics() = 0;
  /// The messages of `topics` (all when empty). ROS 2: Error (kInvalidInput) naming the file,
  /// the channel record and the topic when a topic's schema is not one we can decode.
  virtual MessageView View(const std::vector<std::string>& topics) = 0;
  /// Things that did not stop the reading (a truncated MCAP file), one line each.
  virtual std::vector<std::string> warnings() const { return {}; }
};

/// A ROS 2 bag (rosbag2::Bag::Recognises) or else a ROS 1 bag. Errors (kInvalidInput) name the
/// file.
std::unique_ptr<BagSource> OpenBagSource(const std::filesystem::path& path);

}  // namespace fusion::ros::internal
