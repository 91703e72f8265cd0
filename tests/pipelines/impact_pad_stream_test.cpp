// The impact pad's live path (`underfoot stream` with an impact_pad model): a simulated recording
// written as frame lines and streamed line by line through ImpactPadRecognizer gives exactly the
// impacts, features, labels and probabilities of batch extraction (features::ExtractImpacts) on
// the same frames; and the impact_pad model file round-trips and refuses damaged payloads.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <system_error>
#include <vector>

#include "underfoot/io/model_file.hpp"
#include "underfoot/pipelines/foot_force.hpp"
#include "underfoot/pipelines/impact_pad_model.hpp"

namespace underfoot::pipelines {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

struct BatchImpact {
  features::ImpactPadImpact impact;
  std::size_t run = 0;
};

// A directory of this process's own: CTest runs the tests of this suite in parallel processes.
fs::path ScratchDir() {
  static const fs::path dir = [] {
    const auto d = fs::path(::testing::TempDir()) / ("impact_pad_stream_test_" + std::to_string(::getpid()));
    fs::create_directories(d);
    return d;
  }();
  return dir;
}

struct Shared {
  ImpactPadSessionPlan plan;
  ImpactPadSession session;
  fs::path csv;
  std::vector<std::string> lines;  // the file, line by line
  std::vector<BatchImpact> batch;
  ImpactPadModel model;    // loaded from model_path
  ImpactPadModel trained;  // as TrainImpactPadModel returned it
  fs::path model_path;
};

Shared* shared = nullptr;

// Splits the frames where neither clock has a frame for more than max_gap_s (the stream's session
// rule) and runs batch extraction on each part.
std::vector<features::ImpactPadImpact> BatchBySession(const io::ImpactPadFrames& f,
                                                      const features::ImpactPadFeatureConfig& config,
                                                      double max_gap_s) {
  std::vector<features::ImpactPadImpact> out;
  std::size_t s0 = 0, f0 = 0;
  while (s0 < f.slow.size() || f0 < f.fast.size()) {
    // Walk both clocks merged by time until a gap.
    std::size_t s1 = s0, f1 = f0;
    double last = -1e300;
    bool first = true;
    while (s1 < f.slow.size() || f1 < f.fast.size()) {
      const bool take_fast = s1 == f.slow.size() || (f1 < f.fast.size() && f.fast[f1].time_s < f.slow[s1].time_s);
      const double t = take_fast ? f.fast[f1].time_s : f.slow[s1].time_s;
      if (!first && t - last > max_gap_s) break;
      first = false;
      last = t;
      (take_fast ? f1 : s1)++;
    }
    features::ExtractImpacts(config, std::span(f.slow).subspan(s0, s1 - s0), std::span(f.fast).subspan(f0, f1 - f0),
                             [&](const features::ImpactPadImpact& i, const features::ImpactSegmentView&,
                                 features::ImpactFeatureComputer&) { out.push_back(i); });
    s0 = s1;
    f0 = f1;
  }
  return out;
}

class ImpactPadStreamTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    shared = new Shared;
    auto& s = *shared;
    s.plan.terrains = {0, 4, 6};  // wood board, metal plate, dry mulch
    s.plan.sim.impacts_per_run = 4;
    s.session = SimulateImpactPadSession(s.plan);
    s.csv = ScratchDir() / "recording.csv";
    io::WriteImpactPadCsv(s.csv, s.session.frames.slow, s.session.frames.fast, std::vector<std::string>{"stream test"});
    std::ifstream in(s.csv);
    for (std::string line; std::getline(in, line);) s.lines.push_back(line);

    // Batch: the frames as read back from the file, split into sessions at the gaps.
    const auto frames = io::ReadImpactPadCsv(s.csv);
    const features::ImpactPadFeatureConfig config{};
    for (const auto& i : BatchBySession(frames, config, ImpactPadStreamConfig{}.max_gap_s)) {
      std::size_t run = 0;
      while (run + 1 < s.session.run_spans.size() && i.onset_s > s.session.run_spans[run][1]) ++run;
      s.batch.push_back({i, run});
    }

    // A small forest on the batch features (labels: the run's terrain), through the model file.
    ImpactPadDataset data;
    data.classes.assign(sim::kImpactPadTerrains.begin(), sim::kImpactPadTerrains.end());
    for (const auto& b : s.batch) {
      data.X.insert(data.X.end(), b.impact.features.begin(), b.impact.features.end());
      data.y.push_back(s.plan.terrains[b.run]);
      data.points.push_back({.terrain = s.plan.terrains[b.run], .group = static_cast<int>(b.run)});
    }
    ImpactPadTrainOptions options;
    options.model = models::train::RandomForestParams{.num_trees = 15, .seed = 3, .threads = 2};
    auto model = TrainImpactPadModel(data, config, options);
    model.training_source = "impact_pad_stream_test";
    s.model_path = ScratchDir() / "m.model";
    SaveImpactPadModel(s.model_path, model);
    s.trained = model;
    s.model = LoadImpactPadModel(s.model_path);
  }
  static void TearDownTestSuite() {
    delete shared;
    shared = nullptr;
    std::error_code ec;
    fs::remove_all(ScratchDir(), ec);
  }

  static std::vector<ImpactPadRecognition> Stream(const std::vector<std::string>& lines,
                                                  ImpactPadLiveCounters* counters = nullptr) {
    ImpactPadRecognizer r(shared->model);
    std::vector<ImpactPadRecognition> out;
    for (const auto& l : lines)
      if (r.Step(l) == ImpactPadLineOutcome::kImpact) out.push_back(r.recognition());
    r.Finish();
    if (counters != nullptr) *counters = r.counters();
    return out;
  }
};

TEST_F(ImpactPadStreamTest, TheFileHoldsExactlyTheSimulatedFrames) {
  const auto frames = io::ReadImpactPadCsv(shared->csv);
  const auto& sim = shared->session.frames;
  ASSERT_EQ(frames.slow.size(), sim.slow.size());
  ASSERT_EQ(frames.fast.size(), sim.fast.size());
  EXPECT_EQ(std::memcmp(frames.slow.data(), sim.slow.data(), sim.slow.size() * sizeof(sim.slow[0])), 0);
  EXPECT_EQ(std::memcmp(frames.fast.data(), sim.fast.data(), sim.fast.size() * sizeof(sim.fast[0])), 0);
  // Runs are separated by the plan's gap and the ground truth lies inside its run.
  ASSERT_EQ(shared->session.run_spans.size(), 3u);
  for (std::size_t r = 1; r < 3; ++r)
    EXPECT_NEAR(shared->session.run_spans[r][0] - shared->session.run_spans[r - 1][1], shared->plan.gap_s, 1e-9);
  ASSERT_EQ(shared->session.truth.size(), 12u);
  for (const auto& t : shared->session.truth) {
    EXPECT_GE(t.start_s, shared->session.run_spans[t.run][0]);
    EXPECT_LE(t.end_s, shared->session.run_spans[t.run][1]);
    EXPECT_EQ(t.terrain, shared->plan.terrains[t.run]);
    EXPECT_EQ(t.trial, sim::kImpactPadTrials);  // held out from the training protocol
  }
}

TEST_F(ImpactPadStreamTest, StreamEqualsBatchExactly) {
  ImpactPadLiveCounters c;
  const auto live = Stream(shared->lines, &c);
  const auto& batch = shared->batch;
  // Every simulated impact is found (4 per run), in both paths.
  ASSERT_EQ(batch.size(), 12u);
  ASSERT_EQ(live.size(), batch.size());
  models::MemoryFunction<models::kMaxClasses> memory =
      models::MemoryFunction<models::kMaxClasses>::Make(shared->model.classes.size(), shared->model.memory).value();
  const std::size_t n = shared->model.classes.size();
  std::size_t last_line = 0;
  for (std::size_t i = 0; i < live.size(); ++i) {
    const auto& a = live[i];
    const auto& b = batch[i].impact;
    EXPECT_EQ(a.impact, i + 1);
    EXPECT_EQ(a.session, batch[i].run + 1);
    EXPECT_GT(a.line, last_line);
    last_line = a.line;
    EXPECT_EQ(a.data.start_s, b.start_s) << i;
    EXPECT_EQ(a.data.onset_s, b.onset_s) << i;
    EXPECT_EQ(a.data.offset_s, b.offset_s) << i;
    EXPECT_EQ(a.data.end_s, b.end_s) << i;
    EXPECT_EQ(a.data.triggered, b.triggered) << i;
    for (std::size_t k = 0; k < features::kImpactPadFeatureCount; ++k)
      EXPECT_EQ(a.data.features[k], b.features[k])
          << "impact " << i << " feature " << features::ImpactPadFeatureNames()[k];
    std::array<double, models::kMaxClasses> p{}, s{};
    const auto label = shared->model.classifier->PredictProba(b.features, std::span<double>(p.data(), n));
    memory.Step(std::span<const double>(p.data(), n), std::span<double>(s.data(), n));
    EXPECT_EQ(a.label, label) << i;
    EXPECT_EQ(a.probabilities, p) << i;
    EXPECT_EQ(a.memory_probabilities, s) << i;
    EXPECT_EQ(a.memory_label, static_cast<std::int32_t>(
                                  std::max_element(s.begin(), s.begin() + static_cast<std::ptrdiff_t>(n)) - s.begin()));
    EXPECT_GE(a.latency_us, 0.0);
    // The impact's line is the slow frame that closed it: the first after offset + margin.
    ASSERT_LE(a.line, shared->lines.size());
    EXPECT_EQ(shared->lines[a.line - 1].substr(0, 2), "s,");
  }
  // Counters: every line accounted for, one session per run.
  EXPECT_EQ(c.lines, shared->lines.size());
  EXPECT_EQ(c.slow_frames, shared->session.frames.slow.size());
  EXPECT_EQ(c.fast_frames, shared->session.frames.fast.size());
  EXPECT_EQ(c.comment_lines, 2u);  // the comment and the header
  EXPECT_EQ(c.bad_lines, 0u);
  EXPECT_EQ(c.sessions, 3u);
  EXPECT_EQ(c.impacts, 12u);
  EXPECT_EQ(c.segmentation.impacts, 12u);
  EXPECT_EQ(c.segmentation.slow_frames, c.slow_frames);
  EXPECT_EQ(c.segmentation.fast_frames, c.fast_frames);
}

TEST_F(ImpactPadStreamTest, BadLinesAreSkippedWithoutEffect) {
  auto lines = shared->lines;
  // Garbage every ~150k lines: wrong field counts, words, NaN, a blank line, binary bytes, a
  // frame from the past, a slow line one field short.
  const std::vector<std::string> garbage = {"abc",
                                            "f,1",
                                            "",
                                            "f,nan,0,0",
                                            "s,0.5,1,2",
                                            std::string("\x00\xff\x1b[2J", 6),
                                            "f,0.000001,0,0",
                                            "s,1,1,2,3,4,5,6,7,8,9,10,11,12,0,0,1"};
  std::vector<std::size_t> positions;
  for (std::size_t k = 0; k < garbage.size(); ++k) {
    const std::size_t at = 1000 + k * (lines.size() / (garbage.size() + 1));
    lines.insert(lines.begin() + static_cast<std::ptrdiff_t>(at), garbage[k]);
  }
  ImpactPadRecognizer r(shared->model);
  std::vector<ImpactPadRecognition> live;
  std::vector<io::ImpactPadLineError> errors;
  for (const auto& l : lines) {
    const auto o = r.Step(l);
    if (o == ImpactPadLineOutcome::kImpact) live.push_back(r.recognition());
    if (o == ImpactPadLineOutcome::kBad) errors.push_back(r.error());
  }
  r.Finish();
  EXPECT_EQ(r.counters().bad_lines, garbage.size());
  ASSERT_EQ(errors.size(), garbage.size());
  for (std::size_t k = 0; k < garbage.size(); ++k) {
    EXPECT_EQ(lines[errors[k].line - 1], garbage[k]) << errors[k].Describe();
    EXPECT_GE(errors[k].column, 1u);
    EXPECT_FALSE(errors[k].message.empty());
  }
  EXPECT_NE(errors[2].message.find("empty line"), std::string::npos);
  EXPECT_EQ(errors[6].problem, io::ImpactPadLineProblem::kTimeNotIncreasing);
  const auto clean = Stream(shared->lines);
  ASSERT_EQ(live.size(), clean.size());
  for (std::size_t i = 0; i < live.size(); ++i) {
    EXPECT_EQ(live[i].data.features, clean[i].data.features) << i;
    EXPECT_EQ(live[i].probabilities, clean[i].probabilities) << i;
    EXPECT_EQ(live[i].memory_probabilities, clean[i].memory_probabilities) << i;
  }
}

TEST_F(ImpactPadStreamTest, ModelFileRoundTripGivesIdenticalPredictions) {
  EXPECT_EQ(io::ReadModelFileKind(shared->model_path), "impact_pad");
  const auto& m = shared->model;
  EXPECT_EQ(m.classes.size(), 10u);
  EXPECT_EQ(m.training_rows, shared->batch.size());
  EXPECT_EQ(m.training_source, "impact_pad_stream_test");
  EXPECT_EQ(m.memory.form, models::MemoryForm::kExponential);
  EXPECT_EQ(m.memory.a, 3.0);
  EXPECT_EQ(m.memory.b, 8.0);
  EXPECT_EQ(m.features.nfft, features::ImpactPadFeatureConfig{}.nfft);
  EXPECT_EQ(m.features.on_score, features::ImpactPadFeatureConfig{}.on_score);
  // The unknown score (docs/open_set.md), calibrated over the 3 runs: every impact gets a p-value,
  // and the loaded model gives the same ones as the trained model it was saved from.
  ASSERT_TRUE(m.unknown.has_value());
  const auto loaded = Stream(shared->lines);
  ASSERT_FALSE(loaded.empty());
  std::vector<ImpactPadRecognition> trained;
  {
    ImpactPadRecognizer r(shared->trained);
    for (const auto& l : shared->lines)
      if (r.Step(l) == ImpactPadLineOutcome::kImpact) trained.push_back(r.recognition());
  }
  ASSERT_EQ(trained.size(), loaded.size());
  for (std::size_t i = 0; i < loaded.size(); ++i) {
    EXPECT_GT(loaded[i].p_value, 0.0);
    EXPECT_LE(loaded[i].p_value, 1.0);
    EXPECT_EQ(loaded[i].p_value, trained[i].p_value) << i;
    EXPECT_EQ(loaded[i].unknown, loaded[i].p_value < m.unknown->params().alpha);
  }
  // Saving the loaded model writes the same payload.
  const auto again = ScratchDir() / "again.model";
  SaveImpactPadModel(again, m);
  EXPECT_EQ(io::ReadModelFile(again, "impact_pad"), io::ReadModelFile(shared->model_path, "impact_pad"));
  // A foot-force loader refuses it by kind.
  try {
    LoadFootForceModel(shared->model_path);
    FAIL() << "no error";
  } catch (const io::ModelFileError& e) {
    EXPECT_NE(std::string(e.what()).find("this is a 'impact_pad' model, expected a 'foot_force' model"),
              std::string::npos)
        << e.what();
  }
}

// Loading `payload` must fail with "name: field '<field>': ..." containing `says`.
void ExpectRefused(const json& payload, const std::string& field, const std::string& says) {
  try {
    ImpactPadModelFromJson(payload, "m.model");
    ADD_FAILURE() << "accepted a payload with a bad '" << field << "'";
  } catch (const io::ModelFileError& e) {
    const std::string what = e.what();
    EXPECT_EQ(what.rfind("m.model: field '" + field + "': ", 0), 0u) << what;
    EXPECT_NE(what.find(says), std::string::npos) << what;
  }
}

TEST_F(ImpactPadStreamTest, DamagedPayloadFieldsAreNamed) {
  const json good = io::ReadModelFile(shared->model_path, "impact_pad");
  EXPECT_NO_THROW(ImpactPadModelFromJson(good, "m.model"));
  auto j = good;
  j["setup"] = "foot_force";
  ExpectRefused(j, "setup", "expected \"impact_pad\"");
  j = good;
  j["features"].erase("nfft");
  ExpectRefused(j, "features.nfft", "missing");
  j = good;
  j["features"]["nfft"] = -4096;
  ExpectRefused(j, "features.nfft", "expected an integer >= 0");
  j = good;
  j["features"]["nfft"] = 1000;
  ExpectRefused(j, "features", "nfft");
  j = good;
  j["features"]["margin_s"] = "half a second";
  ExpectRefused(j, "features.margin_s", "expected a number");
  j = good;
  j["feature_names"][3] = "tactile.cell99.max";
  ExpectRefused(j, "feature_names[3]", "this build computes");
  j = good;
  j["feature_names"].erase(80);
  ExpectRefused(j, "feature_names", "expected 81 names, found 80");
  j = good;
  j["classes"].erase(9);
  ExpectRefused(j, "classifier", "has 10 classes, 'classes' names 9");
  j = good;
  j["training"]["classes"] = 11;
  ExpectRefused(j, "training.classes", "11 trained terrains, expected 2..10");
  j = good;
  j["unknown"]["alpha"] = "often";
  ExpectRefused(j, "unknown", "alpha");
  j = good;
  j["unknown"].erase("alpha");
  ExpectRefused(j, "unknown", "alpha");
  // A model file written before the unknown score: loads, without it, and says why.
  j = good;
  j.erase("unknown");
  {
    const auto old = ImpactPadModelFromJson(j, "m.model");
    EXPECT_FALSE(old.unknown.has_value());
    EXPECT_NE(old.unknown_note.find("written before the unknown score existed"), std::string::npos);
    ImpactPadRecognizer r(old);
    std::size_t impacts = 0;
    for (const auto& l : shared->lines) {
      if (r.Step(l) != ImpactPadLineOutcome::kImpact) continue;
      ++impacts;
      EXPECT_TRUE(std::isnan(r.recognition().p_value));
      EXPECT_FALSE(r.recognition().unknown);
    }
    EXPECT_GT(impacts, 0U);
  }
  j = good;
  j["classes"][2] = 7;
  ExpectRefused(j, "classes[2]", "expected a terrain name");
  j = good;
  j["memory"]["form"] = "cubic";
  ExpectRefused(j, "memory.form", "expected linear, polynomial or exponential, found 'cubic'");
  j = good;
  j["memory"]["a"] = 100.0;
  ExpectRefused(j, "memory", "(0, 50)");
  j = good;
  j.erase("classifier");
  ExpectRefused(j, "classifier", "missing");
  j = good;
  j["classifier"]["type"] = "decision_stump";
  ExpectRefused(j, "classifier", "decision_stump");
  j = good;
  j["classifier"]["left"][0] = 1000000;
  ExpectRefused(j, "classifier", "left");
}

TEST_F(ImpactPadStreamTest, DamagedFilesAreRefused) {
  std::ifstream in(shared->model_path, std::ios::binary);
  const std::string image((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  // One digit of the payload changed: still valid JSON, only the CRC tells.
  std::string flipped = image;
  const std::size_t at = image.find("\"threshold\"") + 20;
  ASSERT_LT(at, image.size());
  std::size_t i = at;
  while (!std::isdigit(static_cast<unsigned char>(flipped[i]))) ++i;
  flipped[i] = flipped[i] == '7' ? '3' : '7';
  const auto flipped_path = ScratchDir() / "flipped.model";
  std::ofstream(flipped_path, std::ios::binary) << flipped;
  try {
    LoadImpactPadModel(flipped_path);
    FAIL() << "accepted a flipped byte";
  } catch (const io::ModelFileError& e) {
    EXPECT_NE(std::string(e.what()).find("checksum mismatch"), std::string::npos) << e.what();
  }
  const auto truncated_path = ScratchDir() / "truncated.model";
  std::ofstream(truncated_path, std::ios::binary) << image.substr(0, image.size() / 2);
  try {
    LoadImpactPadModel(truncated_path);
    FAIL() << "accepted a truncated file";
  } catch (const io::ModelFileError& e) {
    EXPECT_NE(std::string(e.what()).find("truncated"), std::string::npos) << e.what();
  }
  const auto junk = ScratchDir() / "junk.model";
  std::ofstream(junk, std::ios::binary) << "hello\n";
  EXPECT_THROW(io::ReadModelFileKind(junk), io::ModelFileError);
  EXPECT_THROW(io::ReadModelFileKind(ScratchDir() / "does_not_exist.model"), io::ModelFileError);
}

// Learning a terrain in the field (docs/open_set.md): a model trained on two of the recording's
// three terrains learns the third from its impacts in the recording, recognises them as it, keeps
// it through its file, and forgets it again; a trained terrain cannot be forgotten.
TEST_F(ImpactPadStreamTest, LearnsAndForgetsATerrain) {
  const auto& s = *shared;
  ImpactPadDataset data;
  data.classes = {"wood_board", "metal_plate"};
  std::vector<double> third;
  std::size_t n_third = 0;
  for (const auto& b : s.batch) {
    if (b.run == 2) {  // dry mulch
      third.insert(third.end(), b.impact.features.begin(), b.impact.features.end());
      ++n_third;
      continue;
    }
    data.X.insert(data.X.end(), b.impact.features.begin(), b.impact.features.end());
    data.y.push_back(static_cast<std::int32_t>(b.run));
    data.points.push_back({.terrain = s.plan.terrains[b.run], .group = static_cast<int>(b.run)});
  }
  ASSERT_GT(n_third, 0U);
  ImpactPadTrainOptions options;
  options.model = models::train::RandomForestParams{.num_trees = 15, .seed = 3, .threads = 2};
  auto m = TrainImpactPadModel(data, features::ImpactPadFeatureConfig{}, options);
  ASSERT_TRUE(m.unknown.has_value());
  EXPECT_EQ(m.trained_classes, 2U);
  const std::size_t reservoir = m.unknown->reference_rows();
  const std::string how = LearnImpactPadClass(m, "dry_mulch", third, n_third);
  EXPECT_NE(how.find("refitted on the reservoir of " + std::to_string(reservoir + n_third) + " impacts"),
            std::string::npos)
      << how;
  ASSERT_EQ(m.classes.size(), 3U);
  EXPECT_EQ(m.classifier->NumClasses(), 3U);
  // Through the file: the learned terrain and the trained count survive; the stream labels the
  // learned impacts as the new terrain (they are its reservoir: a check of the plumbing, the
  // recall on other runs is the open-set study's learning curve).
  const auto path = ScratchDir() / "learned.model";
  SaveImpactPadModel(path, m);
  const auto loaded = LoadImpactPadModel(path);
  EXPECT_EQ(loaded.classes, (std::vector<std::string>{"wood_board", "metal_plate", "dry_mulch"}));
  EXPECT_EQ(loaded.trained_classes, 2U);
  ImpactPadRecognizer r(loaded);
  std::size_t third_seen = 0, third_right = 0;
  for (const auto& l : s.lines) {
    if (r.Step(l) != ImpactPadLineOutcome::kImpact) continue;
    if (r.recognition().session != 3) continue;
    ++third_seen;
    third_right += r.recognition().label == 2 ? 1 : 0;
  }
  EXPECT_EQ(third_seen, n_third);
  EXPECT_EQ(third_right, n_third);
  // The recording's features, as learn reads them: the same impacts.
  std::size_t n_all = 0;
  const auto all = ImpactPadRecordingFeatures(loaded, s.csv, std::nullopt, n_all);
  EXPECT_EQ(n_all, s.batch.size());
  EXPECT_EQ(all.size(), n_all * features::kImpactPadFeatureCount);
  std::size_t n_first = 0;
  (void)ImpactPadRecordingFeatures(loaded, s.csv, 1.0, n_first);
  EXPECT_LT(n_first, n_all);
  // Refusals name the problem.
  EXPECT_THROW(LearnImpactPadClass(m, "dry_mulch", third, n_third), std::invalid_argument);
  EXPECT_THROW(LearnImpactPadClass(m, "bad name!", third, n_third), std::invalid_argument);
  EXPECT_THROW(LearnImpactPadClass(m, "empty", {}, 0), std::invalid_argument);
  EXPECT_EQ(m.classes.size(), 3U);  // a refused learn changes nothing
  EXPECT_EQ(m.unknown->reference_rows(), reservoir + n_third);
  try {
    ForgetImpactPadClass(m, "wood_board");
    FAIL() << "a trained terrain was forgotten";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("one of the terrains the model was trained on"), std::string::npos)
        << e.what();
  }
  ForgetImpactPadClass(m, "dry_mulch");
  EXPECT_EQ(m.classes.size(), 2U);
  EXPECT_EQ(m.classifier->NumClasses(), 2U);
  EXPECT_EQ(m.unknown->reference_rows(), reservoir);
}

TEST(ImpactPadSession, UnknownTerrainAndEmptyPlanAreRefused) {
  ImpactPadSessionPlan plan;
  EXPECT_THROW(SimulateImpactPadSession(plan), std::invalid_argument);
  plan.terrains = {10};
  EXPECT_THROW(SimulateImpactPadSession(plan), std::invalid_argument);
}

}  // namespace
}  // namespace underfoot::pipelines
