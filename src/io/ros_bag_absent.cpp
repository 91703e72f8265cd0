// A build without ROS (CMake did not find roscpp and rosbag_storage): every ROS function says so
// (docs/ros.md, "Building"); nothing else of Underfoot changes.
#include "underfoot/io/ros_bag.hpp"

namespace underfoot::io {
namespace {
[[noreturn]] void NotBuilt(const std::string& what) {
  throw RosError(what +
                 ": this build of Underfoot has no ROS support (CMake did not find roscpp and rosbag_storage; "
                 "scripts/install_deps.sh installs them, then configure again)");
}
}  // namespace

bool RosBuilt() { return false; }

const std::vector<std::string_view>& RosMessageTypes() {
  static const std::vector<std::string_view> none;
  return none;
}

struct RosFieldReader::Impl {};

RosFieldReader::RosFieldReader(std::string topic, std::string type, std::vector<std::string> fields, RosStamp)
    : topic_(std::move(topic)), type_(std::move(type)), fields_(std::move(fields)) {
  NotBuilt("topic " + topic_);
}
RosFieldReader::~RosFieldReader() = default;
RosFieldReader::RosFieldReader(RosFieldReader&&) noexcept = default;
RosFieldReader& RosFieldReader::operator=(RosFieldReader&&) noexcept = default;
std::string RosFieldReader::md5sum() const { return {}; }
bool RosFieldReader::Read(std::span<const std::uint8_t>, double, double&, std::span<double>, std::string& error) const {
  error = "no ROS support in this build";
  return false;
}

BagTopic ReadBagTopic(const std::filesystem::path& path, const std::string&, const std::vector<std::string>&,
                      RosStamp) {
  NotBuilt(path.string());
}

}  // namespace underfoot::io
