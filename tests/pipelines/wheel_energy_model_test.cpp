// The wheel-energy live path: the wheel_energy model file (round trip, refusals naming the field),
// the recognizer's unknown flag on a surface it has never seen and not on known ones, the
// identification of the new surface on command, error events instead of exceptions, and the
// recognizer computing exactly what training computes (K_e after the same start-up cut, the same
// detector decision), from text lines or from frames.
#include "underfoot/pipelines/wheel_energy_model.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "support/scratch_dir.hpp"
#include "underfoot/io/model_file.hpp"

namespace underfoot::pipelines {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

fs::path ScratchDir() { return test_support::ScratchDir("wheel_energy_model_test"); }

// A leg as SimulateSweepLegs makes it (frames from settle_s on), for any list of runs.
EnergyLeg LegOf(const sim::OmniWheelRun& run, int surface, double direction, const WheelEnergyDataOptions& o) {
  const auto samples = ProcessRun(run, o.front_end);
  EnergyLeg leg;
  leg.surface = surface;
  leg.trial = run.trial;
  leg.direction_deg = direction;
  leg.speed_m_s = 0.2;
  for (std::size_t i = 0; i < samples.size(); ++i) {
    if (run.samples[i].time_s < o.settle_s || !samples[i].moving) continue;
    leg.alpha.push_back(samples[i].alpha_deg);
    leg.ke.push_back(samples[i].ke);
  }
  return leg;
}

// A small model trained like TrainWheelEnergyModel but on 24 directions at 0.2 m/s instead of the
// 216-leg sweep (9x less simulation, so the unit tests stay quick in Debug and ASan builds).
const WheelEnergyModel& SmallModel() {
  static const WheelEnergyModel model = [] {
    WheelEnergyTrainOptions o;
    const sim::OmniWheelSimulator sim(o.data.sim);
    std::vector<int> known = {0, 1, 2, 3};
    std::vector<std::vector<EnergyLeg>> model_legs(4), det_legs(4);
    for (const int s : known)
      for (int d = 0; d < 24; ++d) {
        const double dir = 15.0 * d;
        model_legs[static_cast<std::size_t>(s)].push_back(LegOf(sim.Linear(s, dir, 0.2, 2.6, 0), s, dir, o.data));
        det_legs[static_cast<std::size_t>(s)].push_back(LegOf(sim.Linear(s, dir, 0.2, 2.6, 1), s, dir, o.data));
      }
    WheelEnergyModel m;
    m.database = BuildSurfaceDatabase(model_legs, known);
    DetectorWindowConfig wo;
    wo.windows_per_class = 150;
    const auto data = BuildDetectorDataset(det_legs, m.database, known, wo);
    auto det =
        models::train::MakeClassifier(models::train::RandomForestParams{.num_trees = 30, .seed = 1, .threads = 2});
    det->Fit(data.X, data.rows(), kDetectorFeatureCount, data.y, 2);
    m.detector = std::move(det);
    m.detector_rows = data.rows();
    m.training_source = "test: 24 directions x 4 surfaces, trials 0 (models) and 1 (detector)";
    m.model_trials = {0};
    m.detector_trials = {1};
    return m;
  }();
  return model;
}

const WheelEnergySession& Session() {
  // A named plan: GCC 12 -O3 reports a false maybe-uninitialized for a temporary one.
  static const WheelEnergySessionPlan plan;
  static const WheelEnergySession s = SimulateWheelEnergySession(plan);
  return s;
}

std::vector<std::string> Lines(const io::WheelEnergyRecording& r) {
  const auto path = ScratchDir() / "lines.csv";
  io::WriteWheelEnergyCsv(path, r);
  std::ifstream in(path);
  std::vector<std::string> out;
  for (std::string line; std::getline(in, line);) out.push_back(line);
  return out;
}

struct Streamed {
  std::vector<WheelEnergyEvent> events;
  WheelEnergyLiveCounters counters;
  SurfaceDatabase database;
};

Streamed StreamLines(const WheelEnergyModel& model, const std::vector<std::string>& lines) {
  WheelEnergyRecognizer r(model);
  Streamed out;
  for (const auto& l : lines) {
    r.Step(l);
    for (const auto& e : r.events()) out.events.push_back(e);
  }
  out.counters = r.counters();
  out.database = r.database();
  return out;
}

// Everything but the wall-time latency.
void ExpectSameEvents(const std::vector<WheelEnergyEvent>& a, const std::vector<WheelEnergyEvent>& b,
                      bool compare_lines = true) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].kind, b[i].kind) << i;
    if (compare_lines) {
      EXPECT_EQ(a[i].line, b[i].line) << i;
    }
    EXPECT_EQ(a[i].time_s, b[i].time_s) << i;
    EXPECT_EQ(a[i].label, b[i].label) << i;
    EXPECT_EQ(a[i].memberships, b[i].memberships) << i;
    EXPECT_EQ(a[i].unknown, b[i].unknown) << i;
    EXPECT_EQ(a[i].p_different, b[i].p_different) << i;
    EXPECT_EQ(a[i].truth, b[i].truth) << i;
    EXPECT_EQ(ToJson(SurfaceDatabase{{a[i].entry}}), ToJson(SurfaceDatabase{{b[i].entry}})) << i;
    EXPECT_EQ(a[i].message, b[i].message) << i;
  }
}

TEST(WheelEnergyModel, SaveLoadGivesIdenticalRecognitions) {
  const auto& model = SmallModel();
  const auto path = ScratchDir() / "m.model";
  SaveWheelEnergyModel(path, model);
  EXPECT_EQ(io::ReadModelFileKind(path), kWheelEnergyModelKind);
  const auto loaded = LoadWheelEnergyModel(path);
  EXPECT_EQ(WheelEnergyModelToJson(loaded), WheelEnergyModelToJson(model));
  EXPECT_EQ(ToJson(loaded.database), ToJson(model.database));
  const auto lines = Lines(Session().recording);
  const auto a = StreamLines(model, lines);
  const auto b = StreamLines(loaded, lines);
  ASSERT_GT(a.events.size(), 30u);
  ExpectSameEvents(a.events, b.events);
}

// Rewrites the payload with a valid checksum, so only the field check can refuse it.
std::string Refusal(const std::function<void(json&)>& edit) {
  json j = WheelEnergyModelToJson(SmallModel());
  edit(j);
  const auto path = ScratchDir() / "edited.model";
  io::WriteModelFile(path, kWheelEnergyModelKind, j);
  try {
    LoadWheelEnergyModel(path);
  } catch (const io::ModelFileError& e) {
    return e.what();
  }
  return "(loaded)";
}

TEST(WheelEnergyModel, RefusesDamagedFilesNamingTheField) {
  const auto path = ScratchDir() / "good.model";
  SaveWheelEnergyModel(path, SmallModel());
  std::string image;
  {
    std::ifstream in(path, std::ios::binary);
    std::stringstream ss;
    ss << in.rdbuf();
    image = ss.str();
  }
  // One digit of the payload changed: the checksum.
  {
    std::string t = image;
    const std::size_t at = t.find("\"sigma\"");
    ASSERT_NE(at, std::string::npos);
    std::size_t d = t.find_first_of("123456789", at);
    t[d] = t[d] == '7' ? '3' : '7';
    std::ofstream(ScratchDir() / "tampered.model", std::ios::binary) << t;
    EXPECT_THROW(
        {
          try {
            LoadWheelEnergyModel(ScratchDir() / "tampered.model");
          } catch (const io::ModelFileError& e) {
            EXPECT_NE(std::string(e.what()).find("checksum mismatch"), std::string::npos) << e.what();
            throw;
          }
        },
        io::ModelFileError);
  }
  {
    std::ofstream(ScratchDir() / "truncated.model", std::ios::binary) << image.substr(0, image.size() / 2);
    try {
      LoadWheelEnergyModel(ScratchDir() / "truncated.model");
      ADD_FAILURE() << "a truncated model loaded";
    } catch (const io::ModelFileError& e) {
      EXPECT_NE(std::string(e.what()).find("truncated"), std::string::npos) << e.what();
    }
  }
  const auto expect = [](const std::string& msg, const std::string& part) {
    EXPECT_NE(msg.find(part), std::string::npos) << msg << "\n  expected: " << part;
  };
  expect(Refusal([](json& j) { j["memory"].erase("a"); }), "field 'memory.a': missing");
  expect(Refusal([](json& j) { j["memory"]["a"] = 0.0; }), "field 'memory.a': must be in (0, 1]");
  expect(Refusal([](json& j) { j["database"]["surfaces"][2]["sigma"] = -1.0; }),
         "surfaces[2]: field 'sigma' must be > 0");
  expect(Refusal([](json& j) { j["database"]["surfaces"] = json::array(); }),
         "field 'database.surfaces': has 0 surfaces");
  expect(Refusal([](json& j) { j["detector"]["feature_names"][1] = "x"; }), "field 'detector.feature_names[1]'");
  expect(Refusal([](json& j) { j["detector"]["hop"] = 0; }), "field 'detector.hop'");
  expect(Refusal([](json& j) { j["detector"]["window"] = -3; }), "field 'detector.window': expected an integer >= 0");
  expect(Refusal([](json& j) { j["detector"]["classifier"]["type"] = "nope"; }), "field 'detector.classifier'");
  expect(Refusal([](json& j) { j["detector"].erase("classifier"); }), "field 'detector.classifier': missing");
  expect(Refusal([](json& j) {
           j["identification"]["directions_deg"] = {0, 90};
         }),
         "field 'identification.directions_deg': has 2");
  expect(Refusal([](json& j) {
           j["identification"]["directions_deg"] = {0, 90, 92};
         }),
         "field 'identification.directions_deg[2]'");
  expect(Refusal([](json& j) { j["identification"]["seconds_per_direction"] = "1"; }),
         "field 'identification.seconds_per_direction': expected a number");
  expect(Refusal([](json& j) { j["front_end"]["kalman"]["motor"].erase("inertia"); }), "field 'front_end'");
  expect(Refusal([](json& j) { j["startup"].erase("settle_s"); }), "field 'startup.settle_s': missing");
  expect(Refusal([](json& j) { j["setup"] = "impact_pad"; }), "field 'setup'");
  EXPECT_EQ(Refusal([](json&) {}), "(loaded)");
}

// Frames of Linear runs concatenated at the frame rate (each from rest), as the session does.
io::WheelEnergyRecording Concatenate(const std::vector<sim::OmniWheelRun>& runs) {
  io::WheelEnergyRecording r;
  r.has_truth = true;
  std::size_t n = 0;
  for (const auto& run : runs)
    for (const auto& x : run.samples) {
      io::WheelEnergyCsvFrame f;
      f.time_s = static_cast<double>(n++) / 30.0;
      f.current_a = x.current_a;
      f.speed_rad_s = x.speed_rad_s;
      f.setpoint_rad_s = x.speed_setpoint_rad_s;
      f.set_vx_m_s = x.set_vx_m_s;
      f.set_vy_m_s = x.set_vy_m_s;
      f.surface = std::string(sim::kOmniWheelSurfaces[static_cast<std::size_t>(x.surface)]);
      r.frames.push_back(f);
    }
  return r;
}

double FlaggedShare(const std::vector<WheelEnergyEvent>& events) {
  std::size_t n = 0, flagged = 0;
  for (const auto& e : events)
    if (e.kind == WheelEnergyEvent::Kind::kRecognition) ++n, flagged += e.unknown ? 1 : 0;
  return n ? static_cast<double>(flagged) / static_cast<double>(n) : -1.0;
}

// 8 directions x 3 s on one surface in one session (trials 9.. are never trained on).
std::vector<WheelEnergyEvent> DriveOn(int surface, int trial) {
  const sim::OmniWheelSimulator sim(sim::OmniWheelSimConfig{});
  std::vector<sim::OmniWheelRun> runs;
  for (int d = 0; d < 8; ++d) runs.push_back(sim.Linear(surface, 22.5 + 45.0 * d, 0.2, 3.0, trial));
  return StreamLines(SmallModel(), Lines(Concatenate(runs))).events;
}

TEST(WheelEnergyRecognizer, FlagsTheUnknownSurfaceAndNotTheKnownOnes) {
  // Share of decisions flagged "unknown", 4 sessions (trials 9..12) x 19 decisions per surface.
  // Measured with this small model (surface models from one session, 30 trees): artificial grass
  // 0.90; gray 0.08, green 0.35, carpet 0.01, laminate 0.19 (mean 0.16) - a session whose patch
  // sits a few per cent away from the linoleum / laminate model of one other session is flagged in
  // part of its windows. Bounds: grass >= 0.7, each known <= 0.5, their mean <= 0.3.
  std::printf("flagged share over trials 9..12:");
  double known_mean = 0.0;
  for (int s = 0; s < 5; ++s) {
    double share = 0.0;
    for (int trial = 9; trial < 13; ++trial) share += FlaggedShare(DriveOn(s, trial)) / 4.0;
    std::printf(" %s %.2f", std::string(sim::kOmniWheelSurfaces[static_cast<std::size_t>(s)]).c_str(), share);
    if (s == sim::kOmniWheelUnknownSurface) {
      EXPECT_GE(share, 0.7);
    } else {
      EXPECT_LE(share, 0.5) << sim::kOmniWheelSurfaces[static_cast<std::size_t>(s)];
      known_mean += share / 4.0;
    }
  }
  EXPECT_LE(known_mean, 0.3);
  std::printf("\n");
}

TEST(WheelEnergyRecognizer, IdentifiesTheNewSurfaceOnCommand) {
  const auto& s = Session();
  const auto out = StreamLines(SmallModel(), Lines(s.recording));
  std::size_t started = 0, identified = 0, errors = 0;
  double identified_at = 0;
  for (const auto& e : out.events) {
    started += e.kind == WheelEnergyEvent::Kind::kIdentifyStarted ? 1 : 0;
    errors += e.kind == WheelEnergyEvent::Kind::kError ? 1 : 0;
    if (e.kind == WheelEnergyEvent::Kind::kIdentified) {
      ++identified;
      identified_at = e.time_s;
      EXPECT_EQ(e.surface, "artificial_grass");
      EXPECT_EQ(e.entry.source, "identified");
      EXPECT_EQ(e.entry.samples, 9u * 15u);
      EXPECT_EQ(e.samples_per_direction, std::vector<std::size_t>(9, 15));
      EXPECT_EQ(e.entry.directions_deg.size(), 9u);
      // The plan's 9 runs of 0.6 + 0.5 + 0.2 s, completed in the last one.
      EXPECT_GT(e.duration_s, 8 * 1.3);
      EXPECT_LT(e.duration_s, 9 * 1.3);
    }
  }
  EXPECT_EQ(started, 1u);
  EXPECT_EQ(identified, 1u);
  EXPECT_EQ(errors, 0u);
  ASSERT_EQ(out.database.surfaces.size(), 5u);
  EXPECT_EQ(out.database.surfaces[4].name, "artificial_grass");
  // Before: grass flagged; after: grass recognised as itself and not flagged. Measured on this
  // session with the small model: before 8 of 10 decisions flagged (the first ones' windows still
  // hold laminate samples), after 10 of 10 recognised. Bounds 0.5 and 0.6.
  std::size_t before = 0, before_flagged = 0, after = 0, after_right = 0;
  for (const auto& e : out.events) {
    if (e.kind != WheelEnergyEvent::Kind::kRecognition || e.truth != "artificial_grass") continue;
    if (e.time_s < s.identify_start_s) {
      ++before;
      before_flagged += e.unknown ? 1 : 0;
    } else if (e.time_s > identified_at) {
      ++after;
      after_right += !e.unknown && e.label == 4 ? 1 : 0;
    }
  }
  std::printf("grass before: %zu/%zu flagged; after: %zu/%zu recognised\n", before_flagged, before, after_right, after);
  ASSERT_GT(before, 5u);
  ASSERT_GT(after, 5u);
  EXPECT_GE(static_cast<double>(before_flagged) / static_cast<double>(before), 0.5);
  EXPECT_GE(static_cast<double>(after_right) / static_cast<double>(after), 0.6);
}

TEST(WheelEnergyRecognizer, RefusedCommandsAreEventsNotExceptions) {
  WheelEnergyRecognizer r(SmallModel());
  const auto only_error = [&](const std::string& line, const std::string& part) {
    ASSERT_EQ(r.Step(line), WheelEnergyLineOutcome::kCommand) << line;
    ASSERT_EQ(r.events().size(), 1u) << line;
    EXPECT_EQ(r.events()[0].kind, WheelEnergyEvent::Kind::kError) << line;
    EXPECT_NE(r.events()[0].message.find(part), std::string::npos) << r.events()[0].message;
  };
  only_error("!identify laminate", "'laminate' is a measured surface");
  only_error("!identify-end", "no identification is running");
  only_error("!identify-cancel", "no identification is running");
  ASSERT_EQ(r.Step("!identify sand"), WheelEnergyLineOutcome::kCommand);
  ASSERT_EQ(r.events().size(), 1u);
  EXPECT_EQ(r.events()[0].kind, WheelEnergyEvent::Kind::kIdentifyStarted);
  EXPECT_TRUE(r.identifying());
  only_error("!identify gravel", "an identification of 'sand' is running");
  only_error("!identify-end", "samples from 0 of the planned directions, at least 3 needed");
  EXPECT_TRUE(r.identifying());
  ASSERT_EQ(r.Step("!identify-cancel"), WheelEnergyLineOutcome::kCommand);
  EXPECT_EQ(r.events().at(0).kind, WheelEnergyEvent::Kind::kIdentifyCancelled);
  EXPECT_FALSE(r.identifying());
  EXPECT_EQ(r.Step("!forget sand"), WheelEnergyLineOutcome::kBad);
  EXPECT_NE(r.error().Describe().find("unknown command '!forget'"), std::string::npos) << r.error().Describe();
  EXPECT_EQ(r.counters().errors, 5u);
  EXPECT_EQ(r.database().surfaces.size(), 4u);
}

TEST(WheelEnergyRecognizer, IdentifyEndFitsFromTheDirectionsGathered) {
  // Only the first 4 directions of the plan driven, then !identify-end.
  const auto& model = SmallModel();
  const sim::OmniWheelSimulator sim(sim::OmniWheelSimConfig{});
  std::vector<sim::OmniWheelRun> runs;
  for (int k = 0; k < 4; ++k)
    runs.push_back(sim.Linear(4, model.identification.directions_deg[static_cast<std::size_t>(k)], 0.2, 1.3, 9));
  auto rec = Concatenate(runs);
  rec.commands.emplace_back(0, io::WheelEnergyCommand{io::WheelEnergyCommandKind::kIdentify, "grass2"});
  rec.commands.emplace_back(rec.frames.size(), io::WheelEnergyCommand{io::WheelEnergyCommandKind::kIdentifyEnd, {}});
  const auto out = StreamLines(model, Lines(rec));
  ASSERT_FALSE(out.events.empty());
  EXPECT_EQ(out.events.back().kind, WheelEnergyEvent::Kind::kIdentified);
  EXPECT_EQ(out.events.back().samples_per_direction, (std::vector<std::size_t>{15, 15, 15, 15, 0, 0, 0, 0, 0}));
  EXPECT_EQ(out.database.Find("grass2"), 4);
}

TEST(WheelEnergyRecognizer, StreamEqualsTraining) {
  // Concatenated runs from rest: the samples the recognizer uses are exactly the legs training
  // builds (ProcessRun from each run's start, frames from settle_s on), and each decision is
  // DetectUnknown over the last 60 of them.
  const auto& model = SmallModel();
  const sim::OmniWheelSimulator sim(sim::OmniWheelSimConfig{});
  WheelEnergyDataOptions o;
  std::vector<sim::OmniWheelRun> runs;
  std::vector<double> alpha, ke;
  const int surfaces[] = {2, 4, 0, 4};
  for (int k = 0; k < 8; ++k) {
    const int s = surfaces[k % 4];
    runs.push_back(sim.Linear(s, 17.0 + 41.0 * k, 0.1 + 0.05 * (k % 3), 2.0 + 0.3 * k, 9));
    const auto leg = LegOf(runs.back(), s, 0, o);
    alpha.insert(alpha.end(), leg.alpha.begin(), leg.alpha.end());
    ke.insert(ke.end(), leg.ke.begin(), leg.ke.end());
  }
  const auto rec = Concatenate(runs);
  WheelEnergyRecognizer r(model);
  std::vector<double> ua, uk;
  std::vector<WheelEnergyEvent> pushed;
  std::size_t decisions = 0;
  for (const auto& f : rec.frames) {
    r.Step(f);
    if (r.last_sample().used) {
      ua.push_back(r.last_sample().alpha_deg);
      uk.push_back(r.last_sample().ke);
    }
    for (const auto& e : r.events()) {
      pushed.push_back(e);
      if (e.kind != WheelEnergyEvent::Kind::kRecognition) continue;
      ++decisions;
      ASSERT_GE(uk.size(), 60u);
      const std::span<const double> wa(ua.data() + ua.size() - 60, 60), wk(uk.data() + uk.size() - 60, 60);
      const auto d = DetectUnknown(*model.detector, wa, wk, model.database);
      EXPECT_EQ(d.unknown, e.unknown);
      EXPECT_EQ(d.p_different, e.p_different);
      EXPECT_EQ((uk.size() - 60) % model.hop, 0u);
    }
  }
  EXPECT_EQ(ua, alpha);
  EXPECT_EQ(uk, ke);
  EXPECT_EQ(decisions, (uk.size() - 60) / model.hop + 1);
  // The same frames as text lines (written, parsed) give the same events.
  const auto text = StreamLines(model, Lines(rec));
  ExpectSameEvents(pushed, text.events, /*compare_lines=*/false);
}

TEST(WheelEnergyRecognizer, RestAndGapsRestartTheStartUp) {
  const auto& model = SmallModel();
  WheelEnergyRecognizer r(model);
  io::WheelEnergyCsvFrame f;
  f.set_vx_m_s = 0.2;
  f.speed_rad_s = {3, -3, 1};
  f.setpoint_rad_s = {3, -3, 1};
  f.current_a = {0.3, -0.3, 0.1};
  std::size_t used = 0;
  double t = 0;
  const auto step = [&](bool moving, double dt = 1.0 / 30.0) {
    t += dt;
    f.time_s = t;
    f.set_vx_m_s = moving ? 0.2 : 0.0;
    r.Step(f);
    used += r.last_sample().used ? 1 : 0;
    return r.last_sample().used;
  };
  // The first frame counts as the start: 18 frames (0.6 s) not used.
  for (int k = 0; k < 18; ++k) EXPECT_FALSE(step(true)) << k;
  EXPECT_TRUE(step(true));
  EXPECT_FALSE(step(false));  // at rest
  for (int k = 0; k < 17; ++k) EXPECT_FALSE(step(true)) << k;
  EXPECT_TRUE(step(true));
  EXPECT_FALSE(step(true, 0.5));  // a gap: a new session
  EXPECT_EQ(r.counters().sessions, 2u);
  EXPECT_EQ(used, 2u);
  EXPECT_THROW(r.Step(f), std::invalid_argument);  // time not increasing
}

TEST(WheelEnergyModel, SurfaceDatabaseIsSavedAtomically) {
  const auto path = ScratchDir() / "surfaces.sdb";
  SaveSurfaceDatabaseAtomic(path, SmallModel().database);
  EXPECT_EQ(ToJson(LoadSurfaceDatabase(path)), ToJson(SmallModel().database));
  for (const auto& entry : fs::directory_iterator(ScratchDir()))
    EXPECT_EQ(entry.path().string().find(".tmp."), std::string::npos) << entry.path();
  EXPECT_THROW(SaveSurfaceDatabaseAtomic(ScratchDir() / "no" / "such" / "dir.sdb", SmallModel().database),
               std::exception);
}

}  // namespace
}  // namespace underfoot::pipelines
