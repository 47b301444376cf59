#include "ros/bag_source.hpp"

#include <rosbag/exceptions.h>

#include <algorithm>
#include <map>
#include <set>

#include "fusion/ros/convert.hpp"
#include "ros/bag_internal.hpp"

namespace fs = std::filesystem;

namespace fusion::ros::internal {

namespace {
::ros::Time RosTimeOfNs(std::uint64_t ns) {
  ::ros::Time t;
  t.fromNSec(ns);
  return t;
}
}  // namespace

class Ros1Cursor : public MessageCursor {
 public:
  Ros1Cursor(std::unique_ptr<rosbag::View> view, std::string bag)
      : view_(std::move(view)), it_(view_->begin()), bag_(std::move(bag)) {}
  const BagMessage* Next() override {
    if (started_) ++it_;
    started_ = true;
    if (it_ == view_->end()) return nullptr;
    const rosbag::MessageInstance& m = *it_;
    topic_ = m.getTopic();
    datatype_ = m.getDataType();
    msg_.topic_ = &topic_;
    msg_.datatype_ = &datatype_;
    msg_.time_ = m.getTime();
    msg_.ros1_ = &m;
    msg_.bag_ = &bag_;
    return &msg_;
  }

 private:
  std::unique_ptr<rosbag::View> view_;
  rosbag::View::iterator it_;
  bool started_ = false;
  std::string topic_, datatype_, bag_;
  BagMessage msg_;
};

class Ros2Cursor : public MessageCursor {
 public:
  Ros2Cursor(rosbag2::Bag* bag, std::vector<const rosbag2::BagMessageRef*> refs, const std::vector<std::string>* topics,
             const std::vector<std::string>* types)
      : bag_(bag), refs_(std::move(refs)), topics_(topics), types_(types) {}
  const BagMessage* Next() override {
    if (next_ >= refs_.size()) return nullptr;
    const rosbag2::BagMessageRef* ref = refs_[next_++];
    msg_.topic_ = &(*topics_)[ref->topic];
    msg_.datatype_ = &(*types_)[ref->topic];
    msg_.time_ = RosTimeOfNs(ref->time_ns);
    msg_.ros2_ = bag_;
    msg_.ref_ = ref;
    return &msg_;
  }

 private:
  rosbag2::Bag* bag_;
  std::vector<const rosbag2::BagMessageRef*> refs_;
  std::size_t next_ = 0;
  const std::vector<std::string>* topics_;
  const std::vector<std::string>* types_;
  BagMessage msg_;
};

namespace {

class Ros1Source : public BagSource {
 public:
  explicit Ros1Source(const fs::path& path) : path_(path) { OpenBagForReading(path, &bag_); }
  std::vector<BagTopic> Topics() override {
    rosbag::View all(bag_);
    std::map<std::string, std::string> types;
    for (const rosbag::ConnectionInfo* c : all.getConnections()) {
      auto [it, inserted] = types.emplace(c->topic, c->datatype);
      if (!inserted && it->second != c->datatype)
        throw InputError(path_.string() + ": topic " + c->topic + " carries two types (" + it->second + ", " + c->datatype + ")");
    }
    std::vector<BagTopic> out;
    for (const auto& [topic, datatype] : types) {
      BagTopic t;
      t.topic = topic;
      t.datatype = datatype;
      t.messages = rosbag::View(bag_, rosbag::TopicQuery(topic)).size();
      out.push_back(t);
    }
    return out;
  }
  MessageView View(const std::vector<std::string>& topics) override {
    auto view = topics.empty() ? std::make_unique<rosbag::View>(bag_)
                               : std::make_unique<rosbag::View>(bag_, rosbag::TopicQuery(topics));
    const std::size_t n = view->size();
    const ::ros::Time begin = n > 0 ? view->getBeginTime() : ::ros::Time();
    const ::ros::Time end = n > 0 ? view->getEndTime() : ::ros::Time();
    return MessageView(std::make_unique<Ros1Cursor>(std::move(view), path_.string()), n, begin, end);
  }

 private:
  fs::path path_;
  rosbag::Bag bag_;
};

class Ros2Source : public BagSource {
 public:
  explicit Ros2Source(const fs::path& path) : bag_(rosbag2::Bag::Open(path)) {
    for (const auto& t : bag_->topics()) {
      names_.push_back(t.name);
      types_.push_back(rosbag2::Ros1TypeName(t.type));
    }
  }
  std::vector<BagTopic> Topics() override {
    std::vector<BagTopic> out;
    for (std::size_t i = 0; i < bag_->topics().size(); ++i) {
      BagTopic t;
      t.topic = names_[i];
      t.datatype = types_[i];
      t.messages = bag_->topics()[i].messages;
      out.push_back(t);
    }
    std::sort(out.begin(), out.end(), [](const BagTopic& a, const BagTopic& b) { return a.topic < b.topic; });
    return out;
  }
  MessageView View(const std::vector<std::string>& topics) override {
    std::vector<bool> wanted(names_.size(), topics.empty());
    const std::set<std::string> set(topics.begin(), topics.end());
    for (std::size_t i = 0; i < names_.size(); ++i) {
      if (!set.count(names_[i])) continue;
      wanted[i] = true;
      const rosbag2::BagTopic& t = bag_->topics()[i];
      if (t.serialization_format != "cdr")
        throw InputError(t.where + ": topic " + t.name + ": message encoding '" + t.serialization_format +
                         "' cannot be decoded (ROS 2 CDR only)");
      const std::string why = rosbag2::Ros2SchemaMismatch(t.type, t.schema_encoding, t.schema_data);
      if (!why.empty())
        throw InputError(t.where + ": topic " + t.name + ": schema " + t.type + " cannot be decoded (" + why + ")");
    }
    std::vector<const rosbag2::BagMessageRef*> refs;
    for (const auto& m : bag_->messages()) {
      if (!wanted[m.topic]) continue;
      // A ROS 2 log time is any int64 of nanoseconds (the readers refuse negative ones); the
      // import goes through ros::Time (32-bit seconds), which cannot hold one after 2106.
      if (m.time_ns > static_cast<std::uint64_t>(kMaxRosTimeNs))
        throw InputError(bag_->topics()[m.topic].where + ": topic " + bag_->topics()[m.topic].name +
                         ": a message's log time " + std::to_string(static_cast<std::int64_t>(m.time_ns)) +
                         " ns is after " + std::to_string(kMaxRosTimeNs) +
                         " ns, the latest a ROS time holds (32-bit seconds)");
      refs.push_back(&m);
    }
    const ::ros::Time begin = refs.empty() ? ::ros::Time() : RosTimeOfNs(refs.front()->time_ns);
    const ::ros::Time end = refs.empty() ? ::ros::Time() : RosTimeOfNs(refs.back()->time_ns);
    const std::size_t n = refs.size();
    return MessageView(std::make_unique<Ros2Cursor>(bag_.get(), std::move(refs), &names_, &types_), n, begin, end);
  }
  std::vector<std::string> warnings() const override { return bag_->warnings(); }

 private:
  std::unique_ptr<rosbag2::Bag> bag_;
  std::vector<std::string> names_, types_;
};

}  // namespace

std::unique_ptr<BagSource> OpenBagSource(const fs::path& path) {
  if (rosbag2::Bag::Recognises(path)) return std::make_unique<Ros2Source>(path);
  return std::make_unique<Ros1Source>(path);
}

}  // namespace fusion::ros::internal
