// `underfoot ros -m M`: a recipe model as a ROS 1 node (docs/ros.md). Built only with ROS
// (ros.cpp registers the command either way). It subscribes to each recipe stream's topic, reads
// the recipe's fields from each message (io::RosFieldReader, the bag reader's table), steps the
// same live recognizer as `underfoot stream` (pipelines::RecipeLiveRecognizer) and publishes each
// window on ~terrain (underfoot/Terrain) and ~terrain_json (std_msgs/String: the window line of
// `underfoot stream`). ~control (std_msgs/String) takes `underfoot stream`'s control lines
// (!learn NAME [SECONDS], !learn-end, !learn-cancel, !forget NAME: live_learning.hpp), their
// answers published on ~events (and ~terrain_json, where `stream` writes them among the windows). A roscore that
// restarts is noticed (ros::master::check each second) and the node registers again; a publisher that stops and
// restarts is the recognizer's clock rule.
#include "ros_node.hpp"

#include <fmt/format.h>
#include <ros/callback_queue.h>
#include <ros/ros.h>
#include <sys/resource.h>
#include <topic_tools/shape_shifter.h>
#include <underfoot/Terrain.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "live_learning.hpp"
#include "underfoot/io/output_file.hpp"
#include "underfoot/io/ros_bag.hpp"
#include "underfoot/io/ros_messages.hpp"
#include "underfoot/pipelines/recipe_live.hpp"
#include "underfoot/pipelines/recipe_model.hpp"

namespace underfoot::cli {
namespace {

using Terrain = underfoot::Terrain_<io::RosAllocator<void>>;

std::atomic<bool> g_stop{false};
extern "C" void OnRosStopSignal(int /*signal*/) { g_stop = true; }

/// Per stream: where it comes from and what happened to its messages.
struct StreamState {
  std::string topic;
  std::optional<io::RosFieldReader> reader;  // made from the first message's type
  ros::Subscriber subscriber;
  std::uint64_t messages = 0, unreadable = 0;
  std::string last_error;
};

class Node {
 public:
  Node(const RosNodeOptions& o, pipelines::RecipeModel& model)
      : o_(o),
        model_(model),
        recipe_(model.recipe()),
        recognizer_(model, LiveConfig(o)),
        learning_target_(model, recognizer_),
        learning_(learning_target_, o.model_out),
        states_(recipe_.streams.size()) {
    ros::NodeHandle private_nh("~");
    for (std::size_t s = 0; s < recipe_.streams.size(); ++s) {
      const auto& spec = recipe_.streams[s];
      std::string topic = spec.topic;
      if (const auto it = o.topics.find(spec.name); it != o.topics.end()) topic = it->second;
      // A ROS parameter wins over the recipe and the command line: `_wheel_topic:=/husky/joints`.
      private_nh.param<std::string>(spec.name + "_topic", topic, topic);
      if (topic.empty()) {
        throw std::invalid_argument(fmt::format(
            "stream {} of the model's recipe names no topic (a CSV stream): give --topic {}=/TOPIC or the parameter "
            "~{}_topic",
            spec.name, spec.name, spec.name));
      }
      if (spec.fields.size() != spec.channels.size()) {
        throw std::invalid_argument(fmt::format(
            "stream {} of the model's recipe names no message fields (a CSV stream's recipe); train the model from a "
            "recipe whose streams read bags (bag, topic, fields: docs/ros.md)",
            spec.name));
      }
      states_[s].topic = ros::names::resolve(topic);
    }
    Register();
  }

  /// (Re)creates every subscription and publication: at start, and after the master came back.
  void Register() {
    ros::NodeHandle nh, private_nh("~");
    for (std::size_t s = 0; s < states_.size(); ++s) {
      states_[s].subscriber.shutdown();
      states_[s].subscriber = nh.subscribe<topic_tools::ShapeShifter>(
          states_[s].topic, o_.queue,
          boost::function<void(const ros::MessageEvent<topic_tools::ShapeShifter const>&)>(
              [this, s](const ros::MessageEvent<topic_tools::ShapeShifter const>& e) { OnMessage(s, e); }));
    }
    control_.shutdown();
    control_ = private_nh.subscribe<io::ros_msgs::String>(
        "control", 100,
        boost::function<void(const boost::shared_ptr<io::ros_msgs::String const>&)>(
            [this](const boost::shared_ptr<io::ros_msgs::String const>& m) { OnControl(*m); }));
    terrain_.shutdown();
    json_.shutdown();
    events_.shutdown();
    terrain_ = private_nh.advertise<Terrain>("terrain", 100);
    json_ = private_nh.advertise<io::ros_msgs::String>("terrain_json", 100);
    events_ = private_nh.advertise<io::ros_msgs::String>("events", 100);
  }

  void Spin() {
    bool master_up = true;
    auto next_check = std::chrono::steady_clock::now();
    const auto start = std::chrono::steady_clock::now();
    while (!g_stop && ros::ok()) {
      // The master is checked between callbacks: a node that has never reached it waits here.
      ros::getGlobalCallbackQueue()->callAvailable(ros::WallDuration(0.05));
      if (o_.max_windows != 0 && windows_ >= o_.max_windows) break;
      if (std::chrono::steady_clock::now() >= next_check) {
        next_check += std::chrono::seconds(1);
        const bool up = ros::master::check();
        if (up && !master_up) {
          ++master_restarts_;
          Register();
          if (!o_.quiet) std::fprintf(stderr, "underfoot ros: the ROS master is back: registered again\n");
        } else if (!up && master_up && !o_.quiet) {
          std::fprintf(stderr, "underfoot ros: the ROS master is gone; waiting for it\n");
        }
        master_up = up;
      }
    }
    // The windows only the end of input completes (as `underfoot stream` at the end of its files:
    // every stream ended, then the rest): published, and given half a second to reach the
    // subscribers before the node leaves.
    std::vector<pipelines::LiveRecord> out;
    for (std::size_t s = 0; s < states_.size(); ++s) recognizer_.EndStream(s, out);
    recognizer_.Finish(out);
    Publish(out, ros::Time::now());
    learning_.Flush(events_out_);  // a learning under way learns from what it gathered
    const bool answered = !events_out_.empty();
    PublishEvents();
    if (!out.empty() || answered) ros::WallDuration(0.5).sleep();
    wall_s_ = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  }

  [[nodiscard]] nlohmann::ordered_json Health() const {
    using Json = nlohmann::ordered_json;
    Json streams = Json::array();
    for (std::size_t s = 0; s < states_.size(); ++s) {
      const auto& st = states_[s];
      const auto& sc = recognizer_.stream_counters()[s];
      streams.push_back(Json{{"name", recipe_.streams[s].name},
                             {"topic", st.topic},
                             {"type", st.reader ? Json(st.reader->type()) : Json(nullptr)},
                             {"messages", st.messages},
                             {"unreadable", st.unreadable},
                             {"last_error", st.last_error.empty() ? Json(nullptr) : Json(st.last_error)},
                             {"accepted", sc.samples},
                             {"dropped_non_finite", sc.non_finite},
                             {"dropped_not_increasing", sc.not_increasing},
                             {"dropped_duplicate", sc.duplicate},
                             {"dropped_overflow", sc.overflow_dropped},
                             {"silences", sc.silences}});
    }
    rusage u{};
    getrusage(RUSAGE_SELF, &u);
    const double cpu_s = static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
                         1e-6 * static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
    std::vector<double> lat = latency_us_;
    std::sort(lat.begin(), lat.end());
    const auto quantile = [&](double q) {
      return lat.empty()
                 ? Json(nullptr)
                 : Json(lat[std::min(lat.size() - 1, static_cast<std::size_t>(q * static_cast<double>(lat.size())))]);
    };
    const auto& c = recognizer_.counters();
    return Json{{"node", ros::this_node::getName()},
                {"recipe", recipe_.name},
                {"windows_published", windows_},
                {"notices_published", notices_},
                {"clock_resets", c.clock_resets},
                {"skipped_invalid", c.skipped_invalid},
                {"master_restarts", master_restarts_},
                {"control_messages", control_messages_},
                {"learning", learning_.Health()},
                {"latency_us", Json{{"from", "message receipt (transport thread) to publication of its window"},
                                    {"windows", lat.size()},
                                    {"median", quantile(0.5)},
                                    {"p99", quantile(0.99)},
                                    {"max", lat.empty() ? Json(nullptr) : Json(lat.back())}}},
                {"cpu_s", cpu_s},
                {"wall_s", wall_s_},
                {"cpu_share", wall_s_ > 0 ? Json(cpu_s / wall_s_) : Json(nullptr)},
                {"streams", streams}};
  }

  [[nodiscard]] std::uint64_t windows() const { return windows_; }
  /// The reason the node stopped on a message it must refuse (a type it does not read), or empty.
  [[nodiscard]] const std::string& fatal() const { return fatal_; }

 private:
  static pipelines::RecipeLiveConfig LiveConfig(const RosNodeOptions& o) {
    pipelines::RecipeLiveConfig c;
    c.optional_timeout_s = o.optional_timeout_s;
    c.clock_jump_s = o.clock_jump_s;
    return c;
  }

  void OnMessage(std::size_t s, const ros::MessageEvent<topic_tools::ShapeShifter const>& e) {
    try {
      Handle(s, e);
    } catch (const std::exception& ex) {
      // Out of the callback as a stop, not through roscpp's callback queue.
      fatal_ = ex.what();
      g_stop = true;
    }
  }

  /// A control message: one of `stream`'s control lines, the leading '!' optional (YAML reads an
  /// unquoted `data: !learn` as a tag), a trailing newline ignored.
  void OnControl(const io::ros_msgs::String& m) {
    ++control_messages_;
    std::string line(m.data.begin(), m.data.end());
    while (!line.empty() && (line.back() == '\n' || line.back() == '\r')) line.pop_back();
    if (line.empty() || line.front() != '!') line.insert(line.begin(), '!');
    learning_.Command(line, events_out_);
    PublishEvents();
  }

  /// The learning's answers: on ~events, and on ~terrain_json among the windows; on stderr unless -q.
  void PublishEvents() {
    for (auto& e : events_out_) {
      if (!e.empty() && e.back() == '\n') e.pop_back();
      if (!o_.quiet) std::fprintf(stderr, "underfoot ros: %s\n", e.c_str());
      io::ros_msgs::String msg;
      msg.data.assign(e.begin(), e.end());
      events_.publish(msg);
      json_.publish(msg);
    }
    events_out_.clear();
  }

  void Handle(std::size_t s, const ros::MessageEvent<topic_tools::ShapeShifter const>& e) {
    auto& st = states_[s];
    const auto& m = *e.getConstMessage();
    ++st.messages;
    if (!st.reader || st.reader->type() != m.getDataType()) {
      // The type comes with the first message of each publisher: one the node reads, with this
      // build's definition, or the node stops naming the topic and the type.
      const auto& spec = recipe_.streams[s];
      st.reader.emplace(st.topic, m.getDataType(), spec.fields,
                        spec.stamp_from_header ? io::RosStamp::kHeader : io::RosStamp::kReceive);
      if (m.getMD5Sum() != "*" && m.getMD5Sum() != st.reader->md5sum()) {
        throw io::RosError(fmt::format("topic {}: {} from {} has another definition (md5 {}) than this build's ({})",
                                       st.topic, m.getDataType(), e.getPublisherName(), m.getMD5Sum(),
                                       st.reader->md5sum()));
      }
    }
    bytes_.resize(m.size());
    ros::serialization::OStream out(bytes_.data(), static_cast<std::uint32_t>(bytes_.size()));
    m.write(out);
    values_.resize(st.reader->size());
    double t = 0.0;
    std::string error;
    const ros::Time receipt = e.getReceiptTime();
    if (!st.reader->Read(bytes_, static_cast<double>(receipt.toNSec()) * 1e-9, t, values_, error)) {
      // A message that does not read is counted and skipped, as a bad line of `stream` is.
      ++st.unreadable;
      st.last_error = fmt::format("message {}: {}", st.messages, error);
      if (!o_.quiet && st.unreadable <= 5)
        std::fprintf(stderr, "underfoot ros: topic %s, %s\n", st.topic.c_str(), st.last_error.c_str());
      return;
    }
    records_.clear();
    recognizer_.Step(s, t, values_, records_);
    Publish(records_, receipt);
  }

  void Publish(const std::vector<pipelines::LiveRecord>& records, const ros::Time& receipt) {
    for (const auto& r : records) {
      std::string line = pipelines::FormatRecipeRecord(model_, r);
      if (!line.empty() && line.back() == '\n') line.pop_back();
      io::ros_msgs::String json;
      json.data.assign(line.begin(), line.end());
      if (r.kind != pipelines::LiveRecord::Kind::kWindow) {
        json_.publish(json);
        ++notices_;
        if (r.kind == pipelines::LiveRecord::Kind::kClockReset) {
          learning_.Flush(events_out_);  // the time base changed: learn from what was gathered
          PublishEvents();
        }
        continue;
      }
      const auto& w = r.window;
      const auto& classes = model_.classes();
      Terrain msg;
      const auto ns = static_cast<std::int64_t>(std::llround(w.end_s * 1e9));
      if (ns > 0) msg.header.stamp.fromNSec(static_cast<std::uint64_t>(ns));
      msg.header.frame_id.assign(recipe_.name.begin(), recipe_.name.end());
      msg.window = w.window;
      msg.start_s = w.start_s;
      msg.end_s = w.end_s;
      const std::string& view = model_.views[w.view].name;
      msg.view.assign(view.begin(), view.end());
      const std::string& label = classes[static_cast<std::size_t>(w.label)];
      const std::string& smoothed = classes[static_cast<std::size_t>(w.smoothed_label)];
      msg.label.assign(label.begin(), label.end());
      msg.smoothed_label.assign(smoothed.begin(), smoothed.end());
      for (const auto& c : classes) msg.classes.emplace_back(c.begin(), c.end());
      msg.probabilities.assign(w.probabilities.begin(), w.probabilities.end());
      msg.smoothed.assign(w.smoothed.begin(), w.smoothed.end());
      msg.has_p_value = !std::isnan(w.p_value);
      msg.p_value = w.p_value;
      msg.unknown = w.unknown;
      const double latency_us = static_cast<double>((ros::Time::now() - receipt).toNSec()) * 1e-3;
      msg.latency_us = latency_us;
      terrain_.publish(msg);
      json_.publish(json);
      // The publication's latency, measured after both publish calls returned.
      latency_us_.push_back(static_cast<double>((ros::Time::now() - receipt).toNSec()) * 1e-3);
      ++windows_;
      // After the window: it was classified before any learning it ends.
      if (learning_.OnExample(w.start_s, w.end_s, events_out_)) learning_target_.Add(w);
      PublishEvents();
    }
  }

  const RosNodeOptions& o_;
  pipelines::RecipeModel& model_;
  const pipelines::Recipe& recipe_;
  pipelines::RecipeLiveRecognizer recognizer_;
  RecipeLearningTarget learning_target_;
  LiveLearning learning_;
  std::vector<StreamState> states_;
  ros::Subscriber control_;
  ros::Publisher terrain_, json_, events_;
  std::vector<std::string> events_out_;
  std::vector<std::uint8_t> bytes_;
  std::vector<double> values_;
  std::vector<pipelines::LiveRecord> records_;
  std::vector<double> latency_us_;
  std::uint64_t windows_ = 0, notices_ = 0, master_restarts_ = 0, control_messages_ = 0;
  double wall_s_ = 0.0;
  std::string fatal_;
};

}  // namespace

int RunRosNode(const RosNodeOptions& o, std::vector<std::string> ros_args) {
  pipelines::RecipeModel model = pipelines::LoadRecipeModel(o.model);
  // Refused before anything runs.
  if (!o.health_path.empty()) io::AtomicOutputFile probe(o.health_path);
  if (!o.model_out.empty()) io::AtomicOutputFile probe(o.model_out);
  std::vector<char*> argv;
  std::string program = "underfoot";
  argv.push_back(program.data());
  for (auto& a : ros_args) argv.push_back(a.data());
  int argc = static_cast<int>(argv.size());
  ros::init(argc, argv.data(), o.node_name, ros::init_options::NoSigintHandler);
  if (argc > 1) {
    throw std::invalid_argument(
        fmt::format("ros: '{}' is neither an option of underfoot ros nor a ROS argument "
                    "(FROM:=TO, __name:=NAME, _param:=VALUE)",
                    argv[1]));
  }
  std::signal(SIGINT, OnRosStopSignal);
  std::signal(SIGTERM, OnRosStopSignal);
  if (!ros::master::check() && !o.quiet)
    std::fprintf(stderr, "underfoot ros: waiting for the ROS master at %s\n", ros::master::getURI().c_str());
  ros::start();
  Node node(o, model);
  if (!o.quiet) {
    std::fprintf(stderr, "underfoot ros: %s: publishing %s and %s; control lines on %s, answered on %s\n",
                 ros::this_node::getName().c_str(), ros::names::resolve("~terrain").c_str(),
                 ros::names::resolve("~terrain_json").c_str(), ros::names::resolve("~control").c_str(),
                 ros::names::resolve("~events").c_str());
  }
  node.Spin();
  const auto health = node.Health();
  if (!node.fatal().empty()) {
    if (!o.health_path.empty()) io::WriteFileAtomically(o.health_path, health.dump(2) + "\n");
    ros::shutdown();
    throw std::runtime_error(node.fatal());
  }
  if (!o.health_path.empty()) io::WriteFileAtomically(o.health_path, health.dump(2) + "\n");
  if (!o.quiet) std::fprintf(stderr, "underfoot ros: %s\n", health.dump().c_str());
  ros::shutdown();
  return 0;
}

}  // namespace underfoot::cli
