// ROS 1 messages as recordings (ros_bag.hpp, docs/ros.md): the field table and the bag reader.
// Built only when CMake found roscpp and rosbag_storage; ros_bag_absent.cpp stands in otherwise.
#include "underfoot/io/ros_bag.hpp"

#include <fmt/format.h>
#include <ros/serialization.h>
#include <rosbag/bag.h>
#include <rosbag/exceptions.h>
#include <rosbag/view.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <map>
#include <mutex>
#include <utility>
#include <variant>

#include "underfoot/io/ros_messages.hpp"
#include "underfoot/io/shown_text.hpp"

namespace underfoot::io {

bool RosBuilt() { return true; }

const std::vector<std::string_view>& RosMessageTypes() {
  static const std::vector<std::string_view> types{
      "sensor_msgs/Imu",     "sensor_msgs/JointState",     "std_msgs/Float32",
      "std_msgs/Float64",    "std_msgs/Float32MultiArray", "std_msgs/Float64MultiArray",
      "geometry_msgs/Twist", "geometry_msgs/TwistStamped", "geometry_msgs/WrenchStamped"};
  return types;
}

namespace {

/// A ROS time in seconds as the CSV reader makes one from a time column in nanoseconds
/// (time_unit = "ns": the integer read as a double, times 1e-9), so that a bag and the same
/// samples written as CSV with nanosecond times give the same doubles, bit for bit.
double Seconds(const ros::Time& t) { return static_cast<double>(t.toNSec()) * 1e-9; }

/// A field's value from a message; false (with `error`) when this message lacks it.
template <class M>
using Getter = std::function<bool(const M&, double&, std::string&)>;

template <class M>
using FixedFields = std::map<std::string, std::function<double(const M&)>, std::less<>>;

/// "prefix.x", ".y", ".z" of a geometry_msgs/Vector3 reached by `at`.
template <class M, class At>
void AddVector3(FixedFields<M>& f, const std::string& prefix, At at) {
  f[prefix + ".x"] = [at](const M& m) { return at(m).x; };
  f[prefix + ".y"] = [at](const M& m) { return at(m).y; };
  f[prefix + ".z"] = [at](const M& m) { return at(m).z; };
}

template <class M>
FixedFields<M> FixedFieldsOf();

template <>
FixedFields<ros_msgs::Imu> FixedFieldsOf<ros_msgs::Imu>() {
  using M = ros_msgs::Imu;
  FixedFields<M> f;
  f["orientation.x"] = [](const M& m) { return m.orientation.x; };
  f["orientation.y"] = [](const M& m) { return m.orientation.y; };
  f["orientation.z"] = [](const M& m) { return m.orientation.z; };
  f["orientation.w"] = [](const M& m) { return m.orientation.w; };
  AddVector3(
      f, "angular_velocity", [](const M& m) -> const auto& { return m.angular_velocity; });
  AddVector3(
      f, "linear_acceleration", [](const M& m) -> const auto& { return m.linear_acceleration; });
  return f;
}
template <>
FixedFields<ros_msgs::Twist> FixedFieldsOf<ros_msgs::Twist>() {
  using M = ros_msgs::Twist;
  FixedFields<M> f;
  AddVector3(
      f, "linear", [](const M& m) -> const auto& { return m.linear; });
  AddVector3(
      f, "angular", [](const M& m) -> const auto& { return m.angular; });
  return f;
}
template <>
FixedFields<ros_msgs::TwistStamped> FixedFieldsOf<ros_msgs::TwistStamped>() {
  using M = ros_msgs::TwistStamped;
  FixedFields<M> f;
  AddVector3(
      f, "twist.linear", [](const M& m) -> const auto& { return m.twist.linear; });
  AddVector3(
      f, "twist.angular", [](const M& m) -> const auto& { return m.twist.angular; });
  return f;
}
template <>
FixedFields<ros_msgs::WrenchStamped> FixedFieldsOf<ros_msgs::WrenchStamped>() {
  using M = ros_msgs::WrenchStamped;
  FixedFields<M> f;
  AddVector3(
      f, "wrench.force", [](const M& m) -> const auto& { return m.wrench.force; });
  AddVector3(
      f, "wrench.torque", [](const M& m) -> const auto& { return m.wrench.torque; });
  return f;
}
template <>
FixedFields<ros_msgs::Float32> FixedFieldsOf<ros_msgs::Float32>() {
  return {{"data", [](const ros_msgs::Float32& m) { return static_cast<double>(m.data); }}};
}
template <>
FixedFields<ros_msgs::Float64> FixedFieldsOf<ros_msgs::Float64>() {
  return {{"data", [](const ros_msgs::Float64& m) { return m.data; }}};
}

/// The field paths a type has, for messages ("orientation.x, ..." or a pattern).
template <class M>
std::string FieldList() {
  if constexpr (std::is_same_v<M, ros_msgs::JointState>) {
    return "position.NAME, velocity.NAME, effort.NAME (NAME: a joint's name)";
  } else if constexpr (std::is_same_v<M, ros_msgs::Float32MultiArray> ||
                       std::is_same_v<M, ros_msgs::Float64MultiArray>) {
    return "data[I] (I: 0, 1, ...)";
  } else {
    std::string out;
    for (const auto& [name, get] : FixedFieldsOf<M>()) out += (out.empty() ? "" : ", ") + name;
    return out;
  }
}

template <class M>
Getter<M> MakeGetter(const std::string& field, const std::string& topic, const std::string& type) {
  const auto refuse = [&]() -> Getter<M> {
    throw RosError(fmt::format("topic {} ({}): no field \"{}\"; it has {}", ShownText(topic), type, ShownText(field),
                               FieldList<M>()));
  };
  if constexpr (std::is_same_v<M, ros_msgs::JointState>) {
    const auto dot = field.find('.');
    if (dot == std::string::npos || dot + 1 == field.size()) return refuse();
    const std::string part = field.substr(0, dot), joint = field.substr(dot + 1);
    using Vec = decltype(ros_msgs::JointState::position) ros_msgs::JointState::*;
    Vec vec = part == "position"   ? &ros_msgs::JointState::position
              : part == "velocity" ? &ros_msgs::JointState::velocity
              : part == "effort"   ? &ros_msgs::JointState::effort
                                   : nullptr;
    if (vec == nullptr) return refuse();
    return [vec, joint, part](const M& m, double& v, std::string& error) {
      const auto at = std::find_if(m.name.begin(), m.name.end(),
                                   [&](const auto& n) { return std::string_view(n.data(), n.size()) == joint; });
      if (at == m.name.end()) {
        std::string names;
        for (const auto& n : m.name) names += (names.empty() ? "" : ", ") + std::string(n.data(), n.size());
        error = fmt::format("names no joint \"{}\" (it names {})", ShownText(joint),
                            names.empty() ? std::string("none") : ShownText(names));
        return false;
      }
      const auto i = static_cast<std::size_t>(at - m.name.begin());
      if (i >= (m.*vec).size()) {
        error = fmt::format("has {} {} values for {} joints: none for \"{}\"", (m.*vec).size(), part, m.name.size(),
                            ShownText(joint));
        return false;
      }
      v = (m.*vec)[i];
      return true;
    };
  } else if constexpr (std::is_same_v<M, ros_msgs::Float32MultiArray> ||
                       std::is_same_v<M, ros_msgs::Float64MultiArray>) {
    std::size_t index = 0;
    const bool shaped = field.size() > 6 && field.compare(0, 5, "data[") == 0 && field.back() == ']';
    const char* first = field.data() + 5;
    const char* last = field.data() + field.size() - 1;
    if (!shaped || std::from_chars(first, last, index).ptr != last || first == last) return refuse();
    return [index](const M& m, double& v, std::string& error) {
      if (index >= m.data.size()) {
        error = fmt::format("has {} values: no data[{}]", m.data.size(), index);
        return false;
      }
      v = static_cast<double>(m.data[index]);
      return true;
    };
  } else {
    auto fixed = FixedFieldsOf<M>();
    const auto at = fixed.find(field);
    if (at == fixed.end()) return refuse();
    return [get = at->second](const M& m, double& v, std::string&) {
      v = get(m);
      return true;
    };
  }
}

template <class M>
constexpr bool kHasHeader = ros::message_traits::HasHeader<M>::value;

/// The reader of one type: its getters and where its time comes from.
template <class M>
struct TypedReader {
  std::vector<Getter<M>> getters;
  RosStamp stamp = RosStamp::kReceive;

  [[nodiscard]] static std::string Md5() { return ros::message_traits::md5sum<M>(); }

  bool Read(std::span<const std::uint8_t> bytes, double receive_s, double& time_s, std::span<double> values,
            std::string& error) const {
    M m;
    try {
      // IStream reads only; it takes a non-const pointer by its interface.
      ros::serialization::IStream s(const_cast<std::uint8_t*>(bytes.data()), static_cast<std::uint32_t>(bytes.size()));
      ros::serialization::deserialize(s, m);
      if (s.getLength() != 0) {
        error = fmt::format("has {} bytes more than a {} holds", s.getLength(), ros::message_traits::datatype<M>());
        return false;
      }
    } catch (const std::exception& e) {
      error = fmt::format("does not read as a {} ({})", ros::message_traits::datatype<M>(), e.what());
      return false;
    }
    if constexpr (kHasHeader<M>) {
      if (stamp == RosStamp::kHeader) {
        if (m.header.stamp.isZero()) {
          error = "has a zero header stamp (never set by its publisher; stamp = \"receive\" takes the receive time)";
          return false;
        }
        time_s = Seconds(m.header.stamp);
      } else {
        time_s = receive_s;
      }
    } else {
      time_s = receive_s;
    }
    for (std::size_t i = 0; i < getters.size(); ++i) {
      if (!getters[i](m, values[i], error)) return false;
    }
    return true;
  }
};

template <class... M>
using ReaderOf = std::variant<TypedReader<M>...>;

}  // namespace

struct RosFieldReader::Impl {
  ReaderOf<ros_msgs::Imu, ros_msgs::JointState, ros_msgs::Float32, ros_msgs::Float64, ros_msgs::Float32MultiArray,
           ros_msgs::Float64MultiArray, ros_msgs::Twist, ros_msgs::TwistStamped, ros_msgs::WrenchStamped>
      reader;
};

namespace {
template <class M>
bool TryType(const std::string& type, const std::string& topic, const std::vector<std::string>& fields, RosStamp stamp,
             std::unique_ptr<RosFieldReader::Impl>& impl) {
  if (type != ros::message_traits::datatype<M>()) return false;
  if (stamp == RosStamp::kHeader && !kHasHeader<M>) {
    throw RosError(fmt::format(
        "topic {} ({}): the type has no header, so its time cannot come from a header stamp; stamp = \"receive\" "
        "takes the receive time",
        ShownText(topic), type));
  }
  TypedReader<M> r;
  r.stamp = stamp;
  for (const auto& f : fields) r.getters.push_back(MakeGetter<M>(f, topic, type));
  impl = std::make_unique<RosFieldReader::Impl>(RosFieldReader::Impl{std::move(r)});
  return true;
}
}  // namespace

RosFieldReader::RosFieldReader(std::string topic, std::string type, std::vector<std::string> fields, RosStamp stamp)
    : topic_(std::move(topic)), type_(std::move(type)), fields_(std::move(fields)) {
  const bool known = TryType<ros_msgs::Imu>(type_, topic_, fields_, stamp, impl_) ||
                     TryType<ros_msgs::JointState>(type_, topic_, fields_, stamp, impl_) ||
                     TryType<ros_msgs::Float32>(type_, topic_, fields_, stamp, impl_) ||
                     TryType<ros_msgs::Float64>(type_, topic_, fields_, stamp, impl_) ||
                     TryType<ros_msgs::Float32MultiArray>(type_, topic_, fields_, stamp, impl_) ||
                     TryType<ros_msgs::Float64MultiArray>(type_, topic_, fields_, stamp, impl_) ||
                     TryType<ros_msgs::Twist>(type_, topic_, fields_, stamp, impl_) ||
                     TryType<ros_msgs::TwistStamped>(type_, topic_, fields_, stamp, impl_) ||
                     TryType<ros_msgs::WrenchStamped>(type_, topic_, fields_, stamp, impl_);
  if (!known) {
    throw RosError(fmt::format("topic {}: messages of type {} are not read (read are: {})", ShownText(topic_),
                               ShownText(type_), fmt::join(RosMessageTypes(), ", ")));
  }
}

RosFieldReader::~RosFieldReader() = default;
std::string RosFieldReader::md5sum() const {
  return std::visit([](const auto& r) { return r.Md5(); }, impl_->reader);
}
RosFieldReader::RosFieldReader(RosFieldReader&&) noexcept = default;
RosFieldReader& RosFieldReader::operator=(RosFieldReader&&) noexcept = default;

bool RosFieldReader::Read(std::span<const std::uint8_t> bytes, double receive_s, double& time_s,
                          std::span<double> values, std::string& error) const {
  if (values.size() != fields_.size()) {
    error = fmt::format("{} values asked for {} fields", values.size(), fields_.size());
    return false;
  }
  return std::visit([&](const auto& r) { return r.Read(bytes, receive_s, time_s, values, error); }, impl_->reader);
}

BagTopic ReadBagTopic(const std::filesystem::path& path, const std::string& topic,
                      const std::vector<std::string>& fields, RosStamp stamp) {
  const std::string where = path.string();
  // rosbag loads its encryption plugin (pluginlib, class_loader) when a bag opens and unloads it
  // when it closes, and that is not thread-safe: two runs read at once (evaluate reads runs in
  // parallel) fail with "no factory exists for rosbag::NoEncryptor". One bag at a time, from
  // opening to closing (the lock outlives `bag`).
  static std::mutex plugin_mutex;
  const std::lock_guard<std::mutex> lock(plugin_mutex);
  rosbag::Bag bag;
  try {
    bag.open(where, rosbag::bagmode::Read);
  } catch (const rosbag::BagUnindexedException&) {
    throw RosError(
        fmt::format("{}: the bag has no index (it was not closed: a recording cut short); `rosbag reindex "
                    "{}` rebuilds it",
                    where, where));
  } catch (const std::exception& e) {
    throw RosError(fmt::format("{}: not a readable ROS bag ({})", where, e.what()));
  }
  BagTopic out;
  try {
    rosbag::View all(bag);
    std::vector<std::string> topics;
    std::string type, md5;
    for (const rosbag::ConnectionInfo* c : all.getConnections()) {
      if (std::find(topics.begin(), topics.end(), c->topic) == topics.end()) topics.push_back(c->topic);
      if (c->topic != topic) continue;
      if (!type.empty() && (c->datatype != type || c->md5sum != md5)) {
        throw RosError(fmt::format("{}: topic {} carries two message types ({} and {})", where, ShownText(topic), type,
                                   c->datatype));
      }
      type = c->datatype;
      md5 = c->md5sum;
    }
    if (type.empty()) {
      std::sort(topics.begin(), topics.end());
      throw RosError(
          fmt::format("{}: no topic {} (the bag has {})", where, ShownText(topic),
                      topics.empty() ? std::string("no messages") : fmt::format("{}", fmt::join(topics, ", "))));
    }
    RosFieldReader reader(topic, type, fields, stamp);
    if (md5 != "*" && md5 != reader.md5sum()) {
      throw RosError(fmt::format("{}: topic {}: the bag's {} has another definition (md5 {}) than this build's ({})",
                                 where, ShownText(topic), type, md5, reader.md5sum()));
    }
    out.type = type;
    out.columns.assign(fields.size(), {});
    rosbag::View view(bag, rosbag::TopicQuery(topic));
    if (view.size() > kMaxBagTopicMessages) {
      throw RosError(
          fmt::format("{}: topic {} holds {} messages, more than {}, the bound for one topic (a fixed "
                      "bound, docs/formats.md \"Bounds\")",
                      where, ShownText(topic), view.size(), kMaxBagTopicMessages));
    }
    std::vector<std::uint8_t> bytes;
    std::vector<double> values(fields.size());
    std::size_t index = 0;
    for (const rosbag::MessageInstance& m : view) {
      ++index;
      bytes.resize(m.size());
      ros::serialization::OStream s(bytes.data(), static_cast<std::uint32_t>(bytes.size()));
      m.write(s);
      double t = 0.0;
      std::string error;
      if (!reader.Read(bytes, Seconds(m.getTime()), t, values, error)) {
        throw RosError(fmt::format("{}: topic {}, message {}: {}", where, ShownText(topic), index, error));
      }
      out.time.push_back(t);
      for (std::size_t f = 0; f < fields.size(); ++f) out.columns[f].push_back(values[f]);
      out.index.push_back(index);
    }
  } catch (const rosbag::BagException& e) {
    throw RosError(
        fmt::format("{}: the bag does not read to its end ({}); a truncated or damaged file", where, e.what()));
  }
  return out;
}

}  // namespace underfoot::io
