#pragma once
/// Learning a terrain live (docs/open_set.md, "Learning live"): the control lines of a running
/// model, shared by `underfoot stream` (stream_service.cpp: recipe and impact-pad models) and
/// `underfoot ros` (ros_node.cpp). `!learn NAME [SECONDS]` gathers the examples (windows, impacts)
/// that start at or after the command and end within SECONDS (10 by default) of it, then adds the
/// class to the model (what `underfoot learn` does with a recording's first seconds);
/// `!learn-end` learns from what was gathered so far, `!learn-cancel` drops it, `!forget NAME`
/// removes a learned class. Each command answers with an event line (JSON, ending in '\n'); a bad
/// one with {"event":"error",...}, the model unchanged.
///
/// LiveLearning is the commands, their timing and their events; a LearningTarget is the model
/// kind's part: its classes, its clock, the examples it gathered, learning, forgetting, saving.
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

class LearningTarget {
 public:
  virtual ~LearningTarget() = default;
  [[nodiscard]] virtual const std::vector<std::string>& Classes() const = 0;
  /// Throws std::invalid_argument saying why the model cannot learn (no reservoir).
  virtual void CheckCanLearn() const = 0;
  /// The clock: the time of the last sample (NaN before the first) and of the first.
  [[nodiscard]] virtual double ClockTime() const = 0;
  [[nodiscard]] virtual double ClockStart() const = 0;
  /// Gathering starts (true) or is dropped (false).
  virtual void Gathering(bool on) = 0;
  /// What it gathered so far, and what it calls them ("windows", "impacts").
  [[nodiscard]] virtual std::size_t Gathered() const = 0;
  [[nodiscard]] virtual const char* Unit() const = 0;
  /// Learns `name` from what it gathered (and stops gathering); returns the learned event's fields
  /// after "class" and "from_s" (`"windows":N,...`). Throws std::invalid_argument when it cannot.
  virtual std::string Learn(const std::string& name, double seconds) = 0;
  /// Forgets a learned class (throws std::invalid_argument for a trained or unknown one).
  virtual void Forget(const std::string& name) = 0;
  virtual void Save(const std::string& path) const = 0;
};

class LiveLearning {
 public:
  /// `model_out`: written (atomically) after each learn or forget; empty: never written.
  LiveLearning(LearningTarget& target, std::string model_out);

  /// A control line (it starts with '!'): its event line, or lines, appended to `events`.
  void Command(std::string_view line, std::vector<std::string>& events);

  /// Every example (window, impact), after it was delivered: true when it is to be gathered (the
  /// caller hands it to the target); the first one past the seconds ends the learning.
  [[nodiscard]] bool OnExample(double start_s, double end_s, std::vector<std::string>& events);

  /// End of input (or a clock reset): a learning under way learns from what it gathered.
  void Flush(std::vector<std::string>& events);

  [[nodiscard]] bool learning() const { return active_.has_value(); }

  /// The health report's "learning" part.
  [[nodiscard]] nlohmann::ordered_json Health() const;

 private:
  struct Active {
    std::string name;
    double seconds = 10.0;
    double from_s = std::numeric_limits<double>::quiet_NaN();
  };

  void Finish(std::vector<std::string>& events);
  /// Writes the model to --model-out (atomically), when given: `,"saved":"PATH"` for the event.
  std::string Save();

  LearningTarget& target_;
  std::string model_out_;
  std::optional<Active> active_;
  std::uint64_t learned_ = 0, forgotten_ = 0, errors_ = 0;
};

/// A recipe model's part: its windows, LearnClassFromWindows / ForgetClass, SaveRecipeModel.
class RecipeLearningTarget final : public LearningTarget {
 public:
  RecipeLearningTarget(pipelines::RecipeModel& model, pipelines::RecipeLiveRecognizer& recognizer)
      : model_(model), recognizer_(recognizer) {}
  /// A window LiveLearning::OnExample said to gather (its features kept).
  void Add(const pipelines::WindowPrediction& w) { windows_.push_back(w); }

  [[nodiscard]] const std::vector<std::string>& Classes() const override { return model_.classes(); }
  void CheckCanLearn() const override;
  [[nodiscard]] double ClockTime() const override { return recognizer_.clock_time_s(); }
  [[nodiscard]] double ClockStart() const override { return recognizer_.clock_start_s(); }
  void Gathering(bool on) override;
  [[nodiscard]] std::size_t Gathered() const override { return windows_.size(); }
  [[nodiscard]] const char* Unit() const override { return "windows"; }
  std::string Learn(const std::string& name, double seconds) override;
  void Forget(const std::string& name) override;
  void Save(const std::string& path) const override;

 private:
  pipelines::RecipeModel& model_;
  pipelines::RecipeLiveRecognizer& recognizer_;
  std::vector<pipelines::WindowPrediction> windows_;
};

}  // namespace underfoot::cli
