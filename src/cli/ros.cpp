// `underfoot ros -m M [--topic STREAM=/TOPIC] [ROS arguments]`: the node (ros_node.cpp; docs/ros.md).
// A build without ROS keeps the command and says so.
#include <stdexcept>

#include "command.hpp"
#include "ros_node.hpp"
#include "underfoot/io/ros_bag.hpp"

namespace underfoot::cli {
namespace {

class RosCommand final : public Command {
 public:
  explicit RosCommand(CLI::App& app)
      : Command(
            app.add_subcommand("ros",
                               "Run a recipe model as a ROS 1 node (docs/ros.md): subscribe to its streams' topics, "
                               "publish ~terrain (underfoot/Terrain) and ~terrain_json per window")) {
    app_->add_option("-m,--model", o_.model, "Model file (train --recipe with bag streams: topic and fields)")
        ->required();
    app_->add_option("--topic", topics_,
                     "STREAM=/TOPIC: subscribe STREAM to this topic instead of the recipe's (the parameter "
                     "~STREAM_topic wins over both)");
    app_->add_option("--name", o_.node_name, "Node name (default underfoot; __name:= also works)");
    app_->add_option("--queue", o_.queue, "Messages each subscription queues (default 10000)")
        ->check(CLI::Range(1U, 10000000U));
    app_->add_option("--optional-timeout", o_.optional_timeout_s,
                     "Seconds after which a silent optional stream is not waited for (as underfoot stream)")
        ->check(CLI::Range(0.0, 3600.0));
    app_->add_option("--clock-jump", o_.clock_jump_s, "A time jump (s) that restarts the clock (as underfoot stream)")
        ->check(CLI::Range(0.0, 1e9));
    app_->add_option("--max-windows", o_.max_windows, "Stop after this many windows (0 = until SIGINT/SIGTERM)");
    app_->add_option("--health", o_.health_path, "Write the counters, latency and CPU share (JSON) here at exit");
    app_->add_option("--model-out", o_.model_out,
                     "Write the model here (atomically) after each !learn NAME [SECONDS] / !forget NAME on ~control "
                     "(docs/open_set.md, \"Learning live\")");
    app_->add_option("ros_arguments", ros_args_,
                     "ROS arguments, passed to ros::init: remappings FROM:=TO, __name:=NAME, __ns:=NS, private "
                     "parameters _NAME:=VALUE (_wheel_topic:=/husky/joints)");
  }

  void DeclarePaths(CommandPaths& paths) const override {
    paths.In("-m", o_.model);
    paths.Out("--health", o_.health_path);
    paths.Out("--model-out", o_.model_out);
  }

  int Run(const RunContext& ctx) override {
    for (const auto& t : topics_) {
      const auto eq = t.find('=');
      if (eq == std::string::npos || eq == 0 || eq + 1 == t.size())
        throw std::invalid_argument("--topic " + t + ": give STREAM=/TOPIC");
      o_.topics[t.substr(0, eq)] = t.substr(eq + 1);
    }
    o_.quiet = ctx.quiet;
    if (!io::RosBuilt()) {
      throw std::runtime_error(
          "ros: this build of Underfoot has no ROS support (CMake did not find roscpp and rosbag_storage; "
          "scripts/install_deps.sh installs them, then configure again)");
    }
#if UNDERFOOT_HAVE_ROS
    return RunRosNode(o_, ros_args_);
#else
    return 1;
#endif
  }

 private:
  RosNodeOptions o_;
  std::vector<std::string> topics_;
  std::vector<std::string> ros_args_;
};

}  // namespace

std::unique_ptr<Command> MakeRosCommand(CLI::App& app) { return std::make_unique<RosCommand>(app); }

}  // namespace underfoot::cli
