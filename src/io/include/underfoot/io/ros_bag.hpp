#pragma once
/// ROS 1 messages as recordings (docs/ros.md): a bag topic read as one recipe stream, and the one
/// table of which message field is which channel, shared by the bag reader and the node
/// (`underfoot ros`). This header needs no ROS headers: a build without ROS (CMake did not find
/// roscpp) still compiles every caller, and each function then throws RosError saying so.
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace underfoot::io {

/// Every problem with a bag, a topic or a message; what() names the bag (or the topic), the
/// message's index where there is one, and the field.
class RosError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Whether this build has the ROS parts (bags as recordings, `underfoot ros`).
[[nodiscard]] bool RosBuilt();

/// Where a message's time comes from: its header stamp, or when it was received (a bag's record
/// time; the node's clock at arrival).
enum class RosStamp { kHeader, kReceive };

/// The message types read, each with its field paths (docs/ros.md, "Fields"):
///   sensor_msgs/Imu            orientation.{x,y,z,w}, angular_velocity.{x,y,z}, linear_acceleration.{x,y,z}
///   sensor_msgs/JointState     position.NAME, velocity.NAME, effort.NAME (NAME: a joint's name)
///   std_msgs/Float32, Float64  data
///   std_msgs/Float32MultiArray, Float64MultiArray   data[I]
///   geometry_msgs/Twist        linear.{x,y,z}, angular.{x,y,z}
///   geometry_msgs/TwistStamped twist.linear.{x,y,z}, twist.angular.{x,y,z}
///   geometry_msgs/WrenchStamped wrench.force.{x,y,z}, wrench.torque.{x,y,z}
/// Types with a header (Imu, JointState, the Stamped ones) can take their time from it.
[[nodiscard]] const std::vector<std::string_view>& RosMessageTypes();

/// Reads the named fields of one message type, from the message's serialized bytes (as a bag
/// stores them and a subscriber receives them).
class RosFieldReader {
 public:
  /// Compiles `fields` for `type`. Throws RosError naming `topic` and the type for a type that is
  /// not read, a field it does not have, or stamp = kHeader on a type without a header.
  RosFieldReader(std::string topic, std::string type, std::vector<std::string> fields, RosStamp stamp);
  ~RosFieldReader();
  RosFieldReader(RosFieldReader&&) noexcept;
  RosFieldReader& operator=(RosFieldReader&&) noexcept;

  /// One message: its time (seconds; the header stamp, or `receive_s`) and one value per field.
  /// False, with `error` saying what, for bytes that do not deserialize as the type, a joint the
  /// message does not name, an index past the array, or a zero header stamp (never set).
  bool Read(std::span<const std::uint8_t> bytes, double receive_s, double& time_s, std::span<double> values,
            std::string& error) const;

  [[nodiscard]] const std::string& type() const { return type_; }
  [[nodiscard]] const std::string& topic() const { return topic_; }
  [[nodiscard]] std::size_t size() const { return fields_.size(); }
  /// The type's definition checksum in this build (a bag or a publisher with another is refused).
  [[nodiscard]] std::string md5sum() const;

  struct Impl;  ///< the typed reader (ros_bag.cpp)

 private:
  std::string topic_, type_;
  std::vector<std::string> fields_;
  std::unique_ptr<Impl> impl_;
};

/// The most messages one topic of a bag may hold (docs/formats.md, "Bounds"): as many samples as
/// the largest recording CSV can hold (134 M: a 256 MiB file of 2-byte lines); a bag is not read
/// into memory, only the topic's fields, 8 bytes each.
inline constexpr std::size_t kMaxBagTopicMessages = std::size_t{134} * 1000 * 1000;

/// One topic of a bag, read whole: a row per message in the bag's order.
struct BagTopic {
  std::string type;  ///< its message type
  std::vector<double> time;
  std::vector<std::vector<double>> columns;  ///< one per field, in the order asked
  std::vector<std::size_t> index;            ///< per row, the message's 1-based index on the topic
};

/// Reads `topic` of the bag at `path` with a RosFieldReader over `fields`. Throws RosError naming
/// the bag for a file that is not a readable bag (truncated, unindexed: `rosbag reindex`), a
/// topic it lacks (listing the topics it has), two types on the topic, more than
/// kMaxBagTopicMessages messages on it, and a message that does not read (its index on the topic
/// and why).
BagTopic ReadBagTopic(const std::filesystem::path& path, const std::string& topic,
                      const std::vector<std::string>& fields, RosStamp stamp);

}  // namespace underfoot::io
