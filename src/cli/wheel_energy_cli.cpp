// The wheel-energy setup's CLI: simulate a session, train the live model, stream (docs/wheel_energy_live.md).
#include "wheel_energy_cli.hpp"

#include <fmt/format.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "stream_service.hpp"
#include "underfoot/io/model_file.hpp"
#include "underfoot/io/wheel_energy_csv.hpp"
#include "underfoot/pipelines/wheel_energy_model.hpp"

namespace underfoot::cli {
namespace {

namespace fs = std::filesystem;
using Json = nlohmann::ordered_json;

void EnsureParent(const fs::path& p) {
  if (p.has_parent_path()) fs::create_directories(p.parent_path());
}

double Round(double x, double scale) { return std::round(x * scale) / scale; }

Json PerSurface(const pipelines::SurfaceDatabase& db, const std::vector<double>& v) {
  Json j = Json::object();
  for (std::size_t k = 0; k < v.size() && k < db.surfaces.size(); ++k) j[db.surfaces[k].name] = Round(v[k], 1e4);
  return j;
}

}  // namespace

int RunWheelEnergySimulate(const std::string& out, int trial, std::uint64_t seed) {
  pipelines::WheelEnergySessionPlan plan;
  plan.trial = trial;
  plan.sim.seed = seed;
  const auto s = pipelines::SimulateWheelEnergySession(plan);
  std::vector<std::string> comments = {
      fmt::format("underfoot simulate wheel_energy: seed {}, trial {}, {} m/s, runs from rest of {} s; the surface "
                  "column is the ground "
                  "truth (never a feature)",
                  seed, trial, plan.speed_m_s, plan.run_s),
      fmt::format("{} frames at {} Hz; unknown surface from {:.3f} s; '!identify {}' at {:.3f} s",
                  s.recording.frames.size(), plan.sim.sample_rate_hz, s.unknown_start_s, plan.new_surface_name,
                  s.identify_start_s),
      "segments: phase surface direction_deg start_s end_s"};
  for (const auto& g : s.segments)
    comments.push_back(fmt::format("segment {} {} {} {:.4f} {:.4f}", g.phase,
                                   sim::kOmniWheelSurfaces[static_cast<std::size_t>(g.surface)], g.direction_deg,
                                   g.start_s, g.end_s));
  EnsureParent(out);
  io::WriteWheelEnergyCsv(out, s.recording, comments);
  std::cout << fmt::format(
      "wrote {}: {} frames ({:.1f} s), {} runs; unknown surface from {:.3f} s, identification from {:.3f} s\n", out,
      s.recording.frames.size(), s.recording.frames.back().time_s, s.segments.size(), s.unknown_start_s,
      s.identify_start_s);
  return 0;
}

namespace {

/// The wheel-energy stream: frame and command lines (docs/wheel_energy_live.md); one JSON line per
/// event of the recognizer.
class WheelEnergyStreamHandler final : public StreamHandler {
 public:
  WheelEnergyStreamHandler(const std::string& model_path, const std::string& surface_db, const std::string& source_name,
                           bool quiet)
      : model_(pipelines::LoadWheelEnergyModel(model_path)),
        surface_db_(surface_db),
        name_(source_name),
        quiet_(quiet) {
    std::string db_note;
    if (!surface_db.empty()) {
      if (fs::exists(surface_db)) {
        auto db = pipelines::LoadSurfaceDatabase(surface_db);
        if (db.surfaces.empty() || db.surfaces.size() > pipelines::kMaxWheelEnergySurfaces)
          throw io::ModelFileError(fmt::format("{}: field 'surfaces': has {} surfaces, expected 1..{}", surface_db,
                                               db.surfaces.size(), pipelines::kMaxWheelEnergySurfaces));
        model_.database = std::move(db);
        db_note = fmt::format("surface database {}: {} surfaces loaded", surface_db, model_.database.surfaces.size());
      } else {
        db_note = fmt::format("surface database {}: not found, starting from the model's {} surfaces", surface_db,
                              model_.database.surfaces.size());
      }
    }
    recognizer_ = std::make_unique<pipelines::WheelEnergyRecognizer>(model_);
    if (!quiet && !db_note.empty()) std::fprintf(stderr, "stream: %s\n", db_note.c_str());
  }

  void OnLine(std::string_view line, std::uint64_t /*line_no*/, const EmitLine& emit) override {
    auto& recognizer = *recognizer_;
    const auto outcome = recognizer.Step(line);
    if (outcome == pipelines::WheelEnergyLineOutcome::kBad) {
      ++bad_;
      if (!quiet_ && bad_ <= kShownBadLines)
        std::fprintf(stderr, "%s:%s; line skipped\n", name_.c_str(), recognizer.error().Describe().c_str());
      if (!quiet_ && bad_ == kShownBadLines + 1)
        std::fprintf(stderr, "%s: further bad lines are skipped and counted, not shown\n", name_.c_str());
      return;
    }
    for (const auto& e : recognizer.events()) {
      const auto& db = recognizer.database();
      Json j;
      switch (e.kind) {
        case pipelines::WheelEnergyEvent::Kind::kRecognition: {
          const std::string label = db.surfaces[static_cast<std::size_t>(e.label)].name;
          j["type"] = "recognition";
          j["recognition"] = e.recognition;
          j["line"] = e.line;
          j["time_s"] = Round(e.time_s, 1e6);
          j["label"] = label;
          j["decision"] = e.unknown ? std::string("unknown") : label;
          j["unknown"] = e.unknown;
          j["memberships"] = PerSurface(db, e.memberships);
          j["p_different"] = PerSurface(db, e.p_different);
          j["identifying"] = e.identifying;
          j["truth"] = e.truth.empty() ? Json(nullptr) : Json(e.truth);
          j["window_truth"] = e.window_truth.empty() ? Json(nullptr) : Json(e.window_truth);
          j["latency_us"] = Round(e.latency_us, 10);
          break;
        }
        case pipelines::WheelEnergyEvent::Kind::kIdentifyStarted: {
          const auto& p = recognizer.model().identification;
          j = {{"type", "identify_started"},
               {"line", e.line},
               {"time_s", Round(e.time_s, 1e6)},
               {"surface", e.surface},
               {"replaces", e.replaced},
               {"plan",
                {{"directions_deg", p.directions_deg},
                 {"seconds_per_direction", p.seconds_per_direction},
                 {"speed_m_s", p.speed_m_s},
                 {"settle_s", recognizer.model().settle_s}}}};
          break;
        }
        case pipelines::WheelEnergyEvent::Kind::kIdentified: {
          Json saved = nullptr;
          if (!surface_db_.empty()) {
            // A failed save ends the service (docs/stream.md, "Outputs"): the identification would
            // otherwise be lost at the next restart without anyone knowing.
            try {
              pipelines::SaveSurfaceDatabaseAtomic(surface_db_, db);
            } catch (const std::exception& ex) {
              ++db_save_failures_;
              throw StreamWriteError(
                  fmt::format("surface database {}: the identification of '{}' (line {}) was not saved: {}",
                              surface_db_, e.surface, e.line, ex.what()));
            }
            ++db_saves_;
            saved = surface_db_;
          }
          j = {{"type", "identified"},
               {"line", e.line},
               {"time_s", Round(e.time_s, 1e6)},
               {"surface", e.surface},
               {"replaced", e.replaced},
               {"duration_s", Round(e.duration_s, 1e6)},
               {"samples_per_direction", e.samples_per_direction},
               {"directions_deg", e.entry.directions_deg},
               {"amplitude", e.entry.model.amplitude},
               {"sigma", e.entry.sigma},
               {"surfaces", db.Names()},
               {"saved", saved}};
          break;
        }
        case pipelines::WheelEnergyEvent::Kind::kIdentifyCancelled:
          j = {{"type", "identify_cancelled"},
               {"line", e.line},
               {"time_s", Round(e.time_s, 1e6)},
               {"surface", e.surface},
               {"samples_per_direction", e.samples_per_direction}};
          break;
        case pipelines::WheelEnergyEvent::Kind::kError:
          j = {{"type", "error"},
               {"line", e.line},
               {"time_s", Round(e.time_s, 1e6)},
               {"surface", e.surface},
               {"message", e.message}};
          if (!quiet_) std::fprintf(stderr, "%s:%zu: %s\n", name_.c_str(), e.line, e.message.c_str());
          break;
      }
      emit(j.dump() + '\n');
    }
  }

  void AppendHealth(Json& h) const override {
    const auto& c = recognizer_->counters();
    auto& in = h["input"];
    in["malformed"] = c.bad_lines;
    in["frames"] = c.frames;
    in["commands"] = c.commands;
    in["comment_lines"] = c.comment_lines;
    h["recognizer"] = Json{{"kind", "wheel_energy"},
                           {"recognitions", c.recognitions},
                           {"sessions", c.sessions},
                           {"used_samples", c.used_samples},
                           {"unknown_flags", c.unknown_flags},
                           {"identifications", c.identifications},
                           {"errors", c.errors}};
    if (!surface_db_.empty()) {
      h["recognizer"]["surface_db_saves"] = db_saves_;
      h["recognizer"]["surface_db_save_failures"] = db_save_failures_;
    }
  }

  [[nodiscard]] std::string Summary(double wall) const override {
    const auto& c = recognizer_->counters();
    std::string s = fmt::format(
        "stream: {} lines ({} frames, {} commands, {} comment lines), {} bad lines skipped, {} session(s); {} K_e "
        "samples used; {} "
        "recognitions, {} unknown flags, {} identification(s), {} error event(s)\n",
        c.lines, c.frames, c.commands, c.comment_lines, c.bad_lines, c.sessions, c.used_samples, c.recognitions,
        c.unknown_flags, c.identifications, c.errors);
    if (c.truth_scored > 0)
      s += fmt::format(
          "stream: agreement with the truth column: {}/{} recognitions ({:.1f} %); surfaces in the database {}/{} "
          "labelled right and not "
          "flagged, surfaces not in it {}/{} flagged unknown\n",
          c.truth_agree, c.truth_scored,
          100.0 * static_cast<double>(c.truth_agree) / static_cast<double>(c.truth_scored), c.known_agree,
          c.known_scored, c.novel_flagged, c.novel_scored);
    if (c.pure_scored > 0)
      s += fmt::format("stream: agreement over the recognitions whose window lies on one surface: {}/{} ({:.1f} %)\n",
                       c.pure_agree, c.pure_scored,
                       100.0 * static_cast<double>(c.pure_agree) / static_cast<double>(c.pure_scored));
    s += fmt::format(
        "stream: {:.0f} frames/s ({:.3f} s wall); per frame {:.1f} us mean, {:.1f} us max; recognition frames {:.1f} "
        "us mean\n",
        wall > 0 ? static_cast<double>(c.frames) / wall : 0.0, wall,
        c.frames ? c.frame_us_sum / static_cast<double>(c.frames) : 0.0, c.frame_us_max,
        c.recognitions ? c.latency_us_sum / static_cast<double>(c.recognitions) : 0.0);
    return s;
  }

  [[nodiscard]] std::uint64_t Recognitions() const override { return recognizer_->counters().recognitions; }

 private:
  static constexpr std::size_t kShownBadLines = 10;
  pipelines::WheelEnergyModel model_;
  std::unique_ptr<pipelines::WheelEnergyRecognizer> recognizer_;
  std::string surface_db_, name_;
  bool quiet_;
  std::size_t bad_ = 0;
  std::uint64_t db_saves_ = 0, db_save_failures_ = 0;
};

}  // namespace

std::unique_ptr<StreamHandler> MakeWheelEnergyStreamHandler(const std::string& model_path,
                                                            const std::string& surface_db,
                                                            const std::string& source_name, bool quiet) {
  return std::make_unique<WheelEnergyStreamHandler>(model_path, surface_db, source_name, quiet);
}

}  // namespace underfoot::cli
