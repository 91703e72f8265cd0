// The control lines of a running model (live_learning.hpp; docs/open_set.md, "Learning live").
#include "live_learning.hpp"

#include <fmt/format.h>

#include <charconv>
#include <exception>
#include <stdexcept>
#include <system_error>
#include <utility>

#include "underfoot/io/shown_text.hpp"
#include "underfoot/pipelines/recipe_learn.hpp"

namespace underfoot::cli {

LiveLearning::LiveLearning(LearningTarget& target, std::string model_out)
    : target_(target), model_out_(std::move(model_out)) {}

void LiveLearning::Command(std::string_view line, std::vector<std::string>& events) {
  std::vector<std::string> words;
  for (std::size_t i = 1; i < line.size();) {
    const auto next = line.find_first_of(" \t\r", i);
    const auto end = next == std::string_view::npos ? line.size() : next;
    if (end > i) words.emplace_back(line.substr(i, end - i));
    i = end + 1;
  }
  const std::string verb = words.empty() ? std::string() : words.front();
  try {
    if (verb == "learn" && (words.size() == 2 || words.size() == 3)) {
      if (active_)
        throw std::invalid_argument(
            fmt::format("already learning {}: !learn-end or !learn-cancel first", active_->name));
      pipelines::CheckClassName(words[1], target_.Classes());
      target_.CheckCanLearn();
      double seconds = 10.0;
      if (words.size() == 3) {
        const char* first = words[2].data();
        const char* last = first + words[2].size();
        const auto r = std::from_chars(first, last, seconds);
        if (r.ec != std::errc() || r.ptr != last || !(seconds > 0.0) || seconds > 3600.0)
          throw std::invalid_argument(
              fmt::format("!learn {} {}: the seconds must be a number in (0, 3600]", words[1], words[2]));
      }
      // From the next clock sample on (before the clock starts: from its start, as `learn
      // --seconds` counts from a recording's start).
      active_ = Active{words[1], seconds, target_.ClockTime()};
      target_.Gathering(true);
      events.push_back(
          fmt::format("{{\"event\":\"learning\",\"class\":\"{}\",\"seconds\":{},\"from_s\":{}}}\n", words[1], seconds,
                      std::isnan(active_->from_s) ? std::string("null") : fmt::format("{:.17g}", active_->from_s)));
    } else if (verb == "learn-end" && words.size() == 1) {
      if (!active_) throw std::invalid_argument("!learn-end: nothing is being learned");
      Finish(events);
    } else if (verb == "learn-cancel" && words.size() == 1) {
      if (!active_) throw std::invalid_argument("!learn-cancel: nothing is being learned");
      events.push_back(fmt::format("{{\"event\":\"learn_cancelled\",\"class\":\"{}\",\"{}\":{}}}\n", active_->name,
                                   target_.Unit(), target_.Gathered()));
      active_.reset();
      target_.Gathering(false);
    } else if (verb == "forget" && words.size() == 2) {
      if (active_) throw std::invalid_argument(fmt::format("!forget while learning {}", active_->name));
      target_.Forget(words[1]);
      ++forgotten_;
      events.push_back(fmt::format("{{\"event\":\"forgot\",\"class\":\"{}\",\"classes\":{}{}}}\n", words[1],
                                   target_.Classes().size(), Save()));
    } else {
      throw std::invalid_argument(
          fmt::format("'{}' is not a command (!learn NAME [SECONDS], !learn-end, !learn-cancel, !forget NAME)",
                      io::ShownText(std::string(line))));
    }
  } catch (const std::exception& e) {
    ++errors_;
    events.push_back(fmt::format("{{\"event\":\"error\",\"command\":{},\"message\":{}}}\n",
                                 nlohmann::json(io::ShownText(std::string(line))).dump(),
                                 nlohmann::json(e.what()).dump()));
  }
}

bool LiveLearning::OnExample(double start_s, double end_s, std::vector<std::string>& events) {
  if (!active_) return false;
  if (std::isnan(active_->from_s)) active_->from_s = target_.ClockStart();  // from the clock's start
  if (start_s < active_->from_s) return false;                              // began before the command
  if (end_s > active_->from_s + active_->seconds) {
    Finish(events);
    return false;
  }
  return true;
}

void LiveLearning::Flush(std::vector<std::string>& events) {
  if (active_) Finish(events);
}

nlohmann::ordered_json LiveLearning::Health() const {
  return {{"learned", learned_},
          {"forgotten", forgotten_},
          {"command_errors", errors_},
          {"learning", active_ ? nlohmann::ordered_json(active_->name) : nlohmann::ordered_json(nullptr)},
          {"classes", target_.Classes()}};
}

void LiveLearning::Finish(std::vector<std::string>& events) {
  const Active a = std::move(*active_);
  active_.reset();
  try {
    const std::string fields = target_.Learn(a.name, a.seconds);
    ++learned_;
    events.push_back(fmt::format("{{\"event\":\"learned\",\"class\":\"{}\",\"from_s\":{:.17g},{}{}}}\n", a.name,
                                 a.from_s, fields, Save()));
  } catch (const std::exception& e) {
    target_.Gathering(false);
    ++errors_;
    events.push_back(fmt::format("{{\"event\":\"error\",\"command\":\"!learn {}\",\"message\":{}}}\n", a.name,
                                 nlohmann::json(e.what()).dump()));
  }
}

std::string LiveLearning::Save() {
  if (model_out_.empty()) return {};
  target_.Save(model_out_);
  return fmt::format(",\"saved\":{}", nlohmann::json(model_out_).dump());
}

void RecipeLearningTarget::CheckCanLearn() const {
  for (const auto& v : model_.views) {
    if (!v.unknown)
      throw std::invalid_argument(fmt::format(
          "the {} view has no reservoir of training windows to learn from ({}); train with the unknown score "
          "on (unknown.enabled = true, the default)",
          v.name, v.unknown_note.empty() ? std::string("no unknown score") : v.unknown_note));
  }
}

void RecipeLearningTarget::Gathering(bool on) {
  windows_.clear();
  recognizer_.KeepFeatures(on);
}

std::string RecipeLearningTarget::Learn(const std::string& name, double seconds) {
  const std::vector<pipelines::WindowPrediction> windows = std::move(windows_);
  Gathering(false);
  const auto rep = pipelines::LearnClassFromWindows(
      model_, name, windows, fmt::format("the {} s since !learn {} (no window ended in them)", seconds, name));
  recognizer_.ModelChanged();
  std::string views;
  for (std::size_t v = 0; v < model_.views.size(); ++v)
    views += fmt::format("{}{{\"view\":\"{}\",\"windows\":{},\"how\":{}}}", v == 0 ? "" : ",", model_.views[v].name,
                         rep.view_windows[v], nlohmann::json(rep.how[v]).dump());
  return fmt::format("\"windows\":{},\"views\":[{}],\"seconds\":{:.3f}", windows.size(), views, rep.seconds);
}

void RecipeLearningTarget::Forget(const std::string& name) {
  (void)pipelines::ForgetClass(model_, name);
  recognizer_.ModelChanged();
}

void RecipeLearningTarget::Save(const std::string& path) const { pipelines::SaveRecipeModel(path, model_); }

}  // namespace underfoot::cli
