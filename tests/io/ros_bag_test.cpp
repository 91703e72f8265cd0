// Bags as recordings (io/ros_bag.hpp, docs/ros.md): every supported type's fields against the
// values written, times as the CSV reader makes them from nanoseconds, and each refusal naming
// the bag, the topic, the message and the field. Built only with ROS.
#include "underfoot/io/ros_bag.hpp"

#include <gtest/gtest.h>
#include <rosbag/bag.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "support/scratch_dir.hpp"
#include "underfoot/io/ros_messages.hpp"

namespace underfoot::io {
namespace {

namespace fs = std::filesystem;
using test_support::ScratchDir;

fs::path BagPath(const std::string& name) { return ScratchDir("ros_bag_test") / name; }

ros::Time Ns(std::uint64_t ns) {
  ros::Time t;
  t.fromNSec(ns);
  return t;
}

template <class F>
std::string ErrorOf(F&& f) {
  try {
    f();
  } catch (const RosError& e) {
    return e.what();
  }
  return "(no error)";
}

/// A bag with an Imu topic, a JointState topic (names in changing order), a Float64MultiArray,
/// a Twist and a String.
fs::path WriteFixture() {
  const fs::path path = BagPath("fixture.bag");
  rosbag::Bag bag(path.string(), rosbag::bagmode::Write);
  for (std::uint64_t i = 0; i < 4; ++i) {
    const std::uint64_t stamp = 1'000'000'000ULL + i * 10'000'000ULL + 7;  // 1.000000007 s + 10 ms steps
    ros_msgs::Imu imu;
    imu.header.stamp = Ns(stamp);
    imu.angular_velocity.x = 0.5 + static_cast<double>(i);
    imu.angular_velocity.z = -2.0;
    imu.linear_acceleration.z = 9.81;
    imu.orientation.w = 1.0;
    bag.write("/imu", Ns(stamp + 1000), imu);  // received 1 us after its stamp

    ros_msgs::JointState js;
    js.header.stamp = Ns(stamp);
    // The names come in another order on odd messages: fields are found by name, each time.
    std::vector<std::string> names =
        i % 2 == 0 ? std::vector<std::string>{"left", "right"} : std::vector<std::string>{"right", "left"};
    for (const auto& n : names) js.name.emplace_back(n.begin(), n.end());
    const double left = 10.0 + static_cast<double>(i), right = 20.0 + static_cast<double>(i);
    js.velocity = {i % 2 == 0 ? left : right, i % 2 == 0 ? right : left};
    js.effort = {1.0, 2.0};
    bag.write("/joints", Ns(stamp), js);

    ros_msgs::Float64MultiArray arr;
    arr.data = {0.0, 1.0, 2.0 * static_cast<double>(i)};
    bag.write("/array", Ns(stamp), arr);

    ros_msgs::Twist tw;
    tw.linear.x = 0.25 * static_cast<double>(i);
    tw.angular.z = 0.125;
    bag.write("/cmd_vel", Ns(stamp + 5), tw);

    ros_msgs::String s;
    s.data = "hello";
    bag.write("/chatter", Ns(stamp), s);
  }
  bag.close();
  return path;
}

TEST(RosBag, ImuFieldsAndHeaderStampsReadAsWritten) {
  const auto path = WriteFixture();
  const BagTopic t =
      ReadBagTopic(path, "/imu", {"angular_velocity.x", "angular_velocity.z", "linear_acceleration.z", "orientation.w"},
                   RosStamp::kHeader);
  EXPECT_EQ(t.type, "sensor_msgs/Imu");
  ASSERT_EQ(t.time.size(), 4U);
  ASSERT_EQ(t.columns.size(), 4U);
  for (std::size_t i = 0; i < 4; ++i) {
    // The CSV reader's time from a nanosecond column: the integer as a double, times 1e-9.
    const auto ns = 1'000'000'000ULL + i * 10'000'000ULL + 7;
    EXPECT_EQ(t.time[i], static_cast<double>(ns) * 1e-9);
    EXPECT_EQ(t.columns[0][i], 0.5 + static_cast<double>(i));
    EXPECT_EQ(t.columns[1][i], -2.0);
    EXPECT_EQ(t.columns[2][i], 9.81);
    EXPECT_EQ(t.columns[3][i], 1.0);
    EXPECT_EQ(t.index[i], i + 1);
  }
  // stamp = "receive": the bag's record time (1 us later).
  const BagTopic r = ReadBagTopic(path, "/imu", {"angular_velocity.x"}, RosStamp::kReceive);
  EXPECT_EQ(r.time[0], static_cast<double>(1'000'001'007ULL) * 1e-9);
}

TEST(RosBag, JointStateFieldsAreFoundByJointNameInEveryMessage) {
  const auto path = WriteFixture();
  const BagTopic t =
      ReadBagTopic(path, "/joints", {"velocity.left", "velocity.right", "effort.left"}, RosStamp::kHeader);
  ASSERT_EQ(t.time.size(), 4U);
  for (std::size_t i = 0; i < 4; ++i) {
    EXPECT_EQ(t.columns[0][i], 10.0 + static_cast<double>(i)) << i;
    EXPECT_EQ(t.columns[1][i], 20.0 + static_cast<double>(i)) << i;
    // effort = {1, 2} in the message's own name order.
    EXPECT_EQ(t.columns[2][i], i % 2 == 0 ? 1.0 : 2.0) << i;
  }
  const std::string e = ErrorOf([&] { ReadBagTopic(path, "/joints", {"velocity.middle"}, RosStamp::kHeader); });
  EXPECT_NE(e.find("fixture.bag: topic /joints, message 1: names no joint \"middle\" (it names left, right)"),
            std::string::npos)
      << e;
  const std::string p = ErrorOf([&] { ReadBagTopic(path, "/joints", {"position.left"}, RosStamp::kHeader); });
  EXPECT_NE(p.find("message 1: has 0 position values for 2 joints"), std::string::npos) << p;
}

TEST(RosBag, ArraysTwistsAndReceiveTimes) {
  const auto path = WriteFixture();
  const BagTopic a = ReadBagTopic(path, "/array", {"data[2]", "data[0]"}, RosStamp::kReceive);
  ASSERT_EQ(a.time.size(), 4U);
  EXPECT_EQ(a.columns[0][3], 6.0);
  EXPECT_EQ(a.columns[1][3], 0.0);
  const std::string past = ErrorOf([&] { ReadBagTopic(path, "/array", {"data[3]"}, RosStamp::kReceive); });
  EXPECT_NE(past.find("message 1: has 3 values: no data[3]"), std::string::npos) << past;

  const BagTopic tw = ReadBagTopic(path, "/cmd_vel", {"linear.x", "angular.z"}, RosStamp::kReceive);
  EXPECT_EQ(tw.columns[0][2], 0.5);
  EXPECT_EQ(tw.columns[1][2], 0.125);
  EXPECT_EQ(tw.time[0], static_cast<double>(1'000'000'012ULL) * 1e-9);
  // A Twist has no header: its time can only be the receive time.
  const std::string h = ErrorOf([&] { ReadBagTopic(path, "/cmd_vel", {"linear.x"}, RosStamp::kHeader); });
  EXPECT_NE(h.find("topic /cmd_vel (geometry_msgs/Twist): the type has no header"), std::string::npos) << h;
}

TEST(RosBag, RefusalsNameTheBagTheTopicTheTypeAndTheField) {
  const auto path = WriteFixture();
  const std::string type = ErrorOf([&] { ReadBagTopic(path, "/chatter", {"data"}, RosStamp::kReceive); });
  EXPECT_NE(type.find("topic /chatter: messages of type std_msgs/String are not read (read are: sensor_msgs/Imu"),
            std::string::npos)
      << type;
  const std::string field = ErrorOf([&] { ReadBagTopic(path, "/imu", {"angular_velocity.w"}, RosStamp::kHeader); });
  EXPECT_NE(field.find("topic /imu (sensor_msgs/Imu): no field \"angular_velocity.w\"; it has angular_velocity.x"),
            std::string::npos)
      << field;
  const std::string topic = ErrorOf([&] { ReadBagTopic(path, "/wheels", {"data"}, RosStamp::kHeader); });
  EXPECT_NE(topic.find("fixture.bag: no topic /wheels (the bag has /array, /chatter, /cmd_vel, /imu, /joints)"),
            std::string::npos)
      << topic;
  const std::string none = ErrorOf([&] { ReadBagTopic(BagPath("absent.bag"), "/imu", {"data"}, RosStamp::kHeader); });
  EXPECT_NE(none.find("absent.bag: not a readable ROS bag"), std::string::npos) << none;
}

TEST(RosBag, ATruncatedOrGarbageFileIsRefusedNamingItNeverACrash) {
  const auto path = WriteFixture();
  const auto size = fs::file_size(path);
  for (const double keep : {0.0, 0.1, 0.5, 0.9, 0.99}) {
    const fs::path cut = BagPath("cut.bag");
    fs::copy_file(path, cut, fs::copy_options::overwrite_existing);
    fs::resize_file(cut, static_cast<std::uintmax_t>(keep * static_cast<double>(size)));
    const std::string e = ErrorOf([&] { ReadBagTopic(cut, "/imu", {"angular_velocity.x"}, RosStamp::kHeader); });
    EXPECT_NE(e.find("cut.bag"), std::string::npos) << keep << ": " << e;
  }
  const fs::path garbage = BagPath("garbage.bag");
  std::ofstream(garbage) << "#ROSBAG V2.0\nthis is not a bag at all\n";
  const std::string g = ErrorOf([&] { ReadBagTopic(garbage, "/imu", {"angular_velocity.x"}, RosStamp::kHeader); });
  EXPECT_NE(g.find("garbage.bag"), std::string::npos) << g;
}

TEST(RosBag, AZeroHeaderStampIsRefusedWithTheReceiveTimeHint) {
  const fs::path path = BagPath("zero.bag");
  {
    rosbag::Bag bag(path.string(), rosbag::bagmode::Write);
    ros_msgs::Imu imu;  // header.stamp never set
    bag.write("/imu", Ns(5'000'000'000ULL), imu);
  }
  const std::string e = ErrorOf([&] { ReadBagTopic(path, "/imu", {"angular_velocity.x"}, RosStamp::kHeader); });
  EXPECT_NE(e.find("zero.bag: topic /imu, message 1: has a zero header stamp"), std::string::npos) << e;
  const BagTopic r = ReadBagTopic(path, "/imu", {"angular_velocity.x"}, RosStamp::kReceive);
  EXPECT_EQ(r.time[0], 5.0);
}

TEST(RosFieldReader, BytesThatDoNotDeserializeAreAnErrorNotACrash) {
  const RosFieldReader reader("/imu", "sensor_msgs/Imu", {"angular_velocity.x"}, RosStamp::kReceive);
  std::vector<std::uint8_t> bytes(10, 0xFF);
  double t = 0.0, v = 0.0;
  std::string error;
  EXPECT_FALSE(reader.Read(bytes, 1.0, t, std::span<double>(&v, 1), error));
  EXPECT_NE(error.find("does not read as a sensor_msgs/Imu"), std::string::npos) << error;
  EXPECT_TRUE(RosBuilt());
}

}  // namespace
}  // namespace underfoot::io
