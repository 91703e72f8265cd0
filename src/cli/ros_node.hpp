#pragma once
/// `underfoot ros`: a recipe model as a ROS 1 node (docs/ros.md); ros_node.cpp, built with ROS.
#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace underfoot::cli {

struct RosNodeOptions {
  std::string model;
  std::string node_name = "underfoot";
  /// Per recipe stream: a topic in place of the recipe's (the ROS parameter ~<stream>_topic wins).
  std::map<std::string, std::string> topics;
  std::uint32_t queue = 10000;                          ///< each subscription's queue (messages)
  double optional_timeout_s = 0.0, clock_jump_s = 0.0;  ///< as `underfoot stream` (0 = default)
  std::uint64_t max_windows = 0;                        ///< stop after this many windows (0 = never)
  std::string health_path;
  std::string model_out;  ///< written (atomically) after each !learn / !forget; empty: never
  bool quiet = false;
};

/// Runs the node until SIGINT / SIGTERM, ros::shutdown, or max_windows; `ros_args` are the ROS
/// arguments (remappings FROM:=TO, __name:=, _param:=) passed to ros::init.
int RunRosNode(const RosNodeOptions& o, std::vector<std::string> ros_args);

}  // namespace underfoot::cli
