#pragma once
/// Learning a terrain live (docs/open_set.md, "Learning live"): the control lines of a running
/// recipe model, shared by `underfoot stream` (stream_service.cpp) and `underfoot ros`
/// (ros_node.cpp). `!learn NAME [SECONDS]` gathers the windows that start at or after the command
/// and end within SECONDS (10 by default) of it, then adds the class to the model
/// (pipelines::LearnClassFromWindows, what `underfoot learn` does with a recording's first
/// seconds); `!learn-end` learns from what was gathered so far, `!learn-cancel` drops it,
/// `!forget NAME` removes a learned class. Each command answers with an event line (JSON, ending
/// in '\n'); a bad one with {"event":"error",...}, the model unchanged.
#include <cmath>
#include <cstdint>
#include <limits>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "underfoot/pipelines/recipe_live.hpp"
#include "underfoot/pipelines/recipe_model.hpp"

namespace underfoot::cli {

class LiveLearning {
 public:
  /// `model_out`: written (atomically) after each learn or forget; empty: never written.
  LiveLearning(pipelines::RecipeModel& model, pipelines::RecipeLiveRecognizer& recognizer, std::string model_out);

  /// A control line (it starts with '!'): its event line, or lines, appended to `events`.
  void Command(std::string_view line, std::vector<std::string>& events);

  /// Every window record, after it was delivered: gathered while learning; the first window past
  /// the seconds ends the learning.
  void OnWindow(const pipelines::WindowPrediction& w, std::vector<std::string>& events);

  /// End of input (or a clock reset): a learning under way learns from what it gathered.
  void Flush(std::vector<std::string>& events);

  /// The health report's "learning" part.
  [[nodiscard]] nlohmann::ordered_json Health() const;

 private:
  struct Active {
    std::string name;
    double seconds = 10.0;
    double from_s = std::numeric_limits<double>::quiet_NaN();
    std::vector<pipelines::WindowPrediction> windows;
  };

  void Stop();
  void Finish(std::vector<std::string>& events);
  /// Writes the model to --model-out (atomically), when given: `,"saved":"PATH"` for the event.
  std::string Save();

  pipelines::RecipeModel& model_;
  pipelines::RecipeLiveRecognizer& recognizer_;
  std::string model_out_;
  std::optional<Active> active_;
  std::uint64_t learned_ = 0, forgotten_ = 0, errors_ = 0;
};

}  // namespace underfoot::cli
