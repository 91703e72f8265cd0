#pragma once
/// ROS 1 message types as Underfoot compiles them (only in a build with ROS, docs/ros.md). Debian's
/// ROS 1 headers instantiate their messages with std::allocator<void> and ask it for `rebind`,
/// which C++20 removed; the same message templates over RosAllocator (std::allocator plus
/// `rebind`) compile in C++20 and serialize to the same bytes, with the same type names and
/// checksums. Every message Underfoot reads or writes is one of these aliases.
#include <geometry_msgs/Twist.h>
#include <geometry_msgs/TwistStamped.h>
#include <geometry_msgs/WrenchStamped.h>
#include <sensor_msgs/Imu.h>
#include <sensor_msgs/JointState.h>
#include <std_msgs/Float32.h>
#include <std_msgs/Float32MultiArray.h>
#include <std_msgs/Float64.h>
#include <std_msgs/Float64MultiArray.h>
#include <std_msgs/String.h>

#include <memory>

namespace underfoot::io {

template <class T>
struct RosAllocator : std::allocator<T> {
  using std::allocator<T>::allocator;
  template <class U>
  struct rebind {
    using other = RosAllocator<U>;
  };
};

namespace ros_msgs {
using Imu = sensor_msgs::Imu_<RosAllocator<void>>;
using JointState = sensor_msgs::JointState_<RosAllocator<void>>;
using Float32 = std_msgs::Float32_<RosAllocator<void>>;
using Float64 = std_msgs::Float64_<RosAllocator<void>>;
using Float32MultiArray = std_msgs::Float32MultiArray_<RosAllocator<void>>;
using Float64MultiArray = std_msgs::Float64MultiArray_<RosAllocator<void>>;
using Twist = geometry_msgs::Twist_<RosAllocator<void>>;
using TwistStamped = geometry_msgs::TwistStamped_<RosAllocator<void>>;
using WrenchStamped = geometry_msgs::WrenchStamped_<RosAllocator<void>>;
using String = std_msgs::String_<RosAllocator<void>>;
}  // namespace ros_msgs

}  // namespace underfoot::io
