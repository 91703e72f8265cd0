// The recipe runtime (issue 21): recording layouts (time units, a folder per run, trailing
// delimiters), the recipe model file (round trip, every damaged byte refused), batch prediction,
// and the live recognizer giving bit for bit the batch windows: on a synthetic dataset whose
// optional stream starts late, has a gap and ends early, and on BorealTC runs (MIXED included).
#include <fmt/format.h>
#include <fmt/ranges.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>

#include "underfoot/features/recipe_front_end.hpp"
#include "underfoot/io/model_file.hpp"
#include "underfoot/pipelines/mcu_export.hpp"
#include "underfoot/pipelines/recipe_front_end_spec.hpp"
#include "underfoot/pipelines/recipe_learn.hpp"
#include "underfoot/pipelines/recipe_live.hpp"
#include "underfoot/pipelines/recipe_model.hpp"

namespace underfoot::pipelines {
namespace {
namespace fs = std::filesystem;

std::string RecipeText(const std::string& wheel_file, const std::string& extra_wheel_keys) {
  return fmt::format(R"toml(recipe_version = 1
name = "rt"
[dataset]
label = "folder"
classes = ["A", "B"]
[streams.w]
file = "{}"
time_column = "time"
channels = ["c", "v"]
{}
[streams.i]
file = "{}"
time_column = "t"
channels = ["ax"]
required = false
[clock]
rate_hz = 20
[derived]
p = "c * v"
q = "ax / max(abs(c), 0.1)"
[windows]
length_s = 1.0
hop_s = 0.25
[[features]]
channels = ["c", "v", "p"]
stats = ["mean", "std", "wl"]
[[features]]
channels = ["ax", "q"]
stats = ["mean", "std", "hjorth_mobility"]
[[features]]
channels = ["ax"]
bands_hz = [[0, 2], [2, 5]]
nfft = 32
[[features]]
correlations = [["c", "ax"]]
[model]
type = "random_forest"
num_trees = 8
[smoothing]
type = "hmm"
switch_probability = 0.01
[evaluation]
partition_s = 4.0
)toml",
                     wheel_file, extra_wheel_keys,
                     wheel_file.find('/') != std::string::npos ? "{run}/imu.csv" : "i_{run}.csv");
}

class RecipeRuntime : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / fmt::format("underfoot_recipe_runtime_{}", ::getpid());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  void Write(const fs::path& rel, const std::string& text) {
    fs::create_directories((dir_ / rel).parent_path());
    std::ofstream(dir_ / rel) << text;
  }
  /// Wheel at 8 Hz: class B has a larger, faster current.
  static std::string Wheel(int label, int run, double seconds, double time_scale = 1.0, bool trailing = false) {
    std::string s = "time,c,v\n";  // loggers that end rows in a delimiter often write the header without one
    for (int i = 0; i * 0.125 <= seconds + 1e-9; ++i) {
      const double t = i * 0.125;
      const double c = (1.0 + label) * std::sin((1.0 + 2.0 * label) * t + run) + 0.05 * ((i * 7 + run) % 5);
      const double t_out = t / time_scale;
      s += time_scale == 1.0 ? fmt::format("{},{},{}{}\n", t_out, c, 1.0 + 0.1 * std::cos(t), trailing ? "," : "")
                             : fmt::format("{:.0f},{},{}{}\n", t_out, c, 1.0 + 0.1 * std::cos(t), trailing ? "," : "");
    }
    return s;
  }
  /// IMU at 40 Hz from `from` to `to` seconds, with a hole between `gap_from` and `gap_to`.
  static std::string Imu(int label, double from, double to, double gap_from = -1, double gap_to = -1) {
    std::string s = "t,ax\n";
    for (int i = 0; i * 0.025 <= to + 1e-9; ++i) {
      const double t = i * 0.025;
      if (t < from - 1e-9 || (t > gap_from && t < gap_to)) continue;
      s += fmt::format("{},{}\n", t, std::cos((3.0 + 4.0 * label) * t) + 0.02 * (i % 11));
    }
    return s;
  }
  void WriteDataset() {
    for (int label = 0; label < 2; ++label) {
      const std::string cls = label == 0 ? "A" : "B";
      for (int run = 0; run < 3; ++run) {
        Write(fmt::format("{}/w_{:02}.csv", cls, run), Wheel(label, run, 20));
        if (run < 2) Write(fmt::format("{}/i_{:02}.csv", cls, run), Imu(label, 0, 20));
      }
    }
  }
  fs::path dir_;
};

/// Every sample of a run's files, in time order (ties in stream order), as the stream service
/// merges replayed inputs; each file read through the live line parser (a header line first).
struct ReplaySample {
  double t;
  std::size_t stream;
  std::vector<double> values;
};
std::vector<ReplaySample> TimeOrderedSamples(const RecipeModel& model, const RunInfo& run) {
  std::vector<ReplaySample> samples;
  for (std::size_t s = 0; s < run.files.size(); ++s) {
    if (!run.files[s]) continue;
    RecipeLineParser parser(model.recipe(), s);
    std::ifstream in(*run.files[s]);
    std::string line;
    while (std::getline(in, line)) {
      const auto r = parser.Parse(line);
      if (r.status == RecipeLineParser::Status::kSample)
        samples.push_back({r.time_s, s, {r.values.begin(), r.values.end()}});
      EXPECT_NE(r.status, RecipeLineParser::Status::kBad) << r.error;
    }
  }
  std::stable_sort(samples.begin(), samples.end(),
                   [](const ReplaySample& a, const ReplaySample& b) { return a.t < b.t; });
  return samples;
}

/// Replays a run's files through the live recognizer, as `stream --input w=... --input i=...` does.
std::vector<WindowPrediction> Replay(const RecipeModel& model, const RunInfo& run,
                                     RecipeLiveRecognizer* out_recognizer = nullptr) {
  RecipeLiveRecognizer own(model, RecipeLiveConfig{.keep_features = true});
  RecipeLiveRecognizer& live = out_recognizer != nullptr ? *out_recognizer : own;
  const auto samples = TimeOrderedSamples(model, run);
  std::vector<LiveRecord> records;
  for (std::size_t s = 0; s < run.files.size(); ++s) {
    if (!run.files[s]) live.EndStream(s, records);
  }
  for (const auto& s : samples) live.Step(s.stream, s.t, s.values, records);
  live.Finish(records);
  std::vector<WindowPrediction> windows;
  for (auto& r : records) {
    if (r.kind == LiveRecord::Kind::kWindow) windows.push_back(std::move(r.window));
  }
  return windows;
}

bool SameBits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

/// Every window equal bit for bit: position, time, view, features, probabilities, smoothing.
void ExpectSameWindows(const std::vector<WindowPrediction>& batch, const std::vector<WindowPrediction>& live,
                       const std::string& what) {
  ASSERT_EQ(batch.size(), live.size()) << what;
  for (std::size_t i = 0; i < batch.size(); ++i) {
    const auto& a = batch[i];
    const auto& b = live[i];
    ASSERT_EQ(a.window, b.window) << what << " window #" << i;
    ASSERT_EQ(a.view, b.view) << what << " window " << a.window;
    ASSERT_TRUE(SameBits(a.end_s, b.end_s)) << what << " window " << a.window;
    ASSERT_EQ(a.features.size(), b.features.size());
    for (std::size_t f = 0; f < a.features.size(); ++f) {
      ASSERT_TRUE(SameBits(a.features[f], b.features[f]) || (std::isnan(a.features[f]) && std::isnan(b.features[f])))
          << what << " window " << a.window << " feature " << f << ": " << a.features[f] << " vs " << b.features[f];
    }
    ASSERT_EQ(a.label, b.label);
    // The unknown score (docs/open_set.md) too: the same smoothing state in both paths.
    ASSERT_TRUE(SameBits(a.p_value, b.p_value) || (std::isnan(a.p_value) && std::isnan(b.p_value)))
        << what << " window " << a.window << ": p " << a.p_value << " vs " << b.p_value;
    ASSERT_EQ(a.unknown, b.unknown) << what << " window " << a.window;
    for (std::size_t c = 0; c < a.probabilities.size(); ++c) {
      ASSERT_TRUE(SameBits(a.probabilities[c], b.probabilities[c])) << what << " window " << a.window;
      ASSERT_TRUE(SameBits(a.smoothed[c], b.smoothed[c])) << what << " window " << a.window;
    }
  }
}

/// The heap-free front end (the firmware's) over the same time-ordered samples as Replay: every
/// window's features, to compare with the batch path's.
using TestFrontEnd = features::RecipeFrontEnd<4, 8, 32, 4096, 256, 256, 256, 16, 16>;
std::vector<std::pair<std::uint32_t, std::vector<double>>> FrontEndWindows(const RecipeModel& model,
                                                                           const RunInfo& run) {
  OwnedRecipeFrontEndSpec spec;
  MakeRecipeFrontEndSpec(model, RecipeLiveConfig{}, spec);
  EXPECT_TRUE(TestFrontEnd::Check(spec.spec).has_value());
  auto fe = std::make_unique<TestFrontEnd>();
  fe->Start();
  const auto samples = TimeOrderedSamples(model, run);
  std::vector<std::pair<std::uint32_t, std::vector<double>>> out;
  const auto on_window = [&](const features::RecipeWindow& w) {
    if (w.valid_streams != 0) out.emplace_back(w.index, std::vector<double>(w.features.begin(), w.features.end()));
  };
  for (std::size_t s = 0; s < run.files.size(); ++s) {
    if (!run.files[s]) fe->EndStream(spec.spec, s, on_window);
  }
  for (const auto& s : samples) fe->Step(spec.spec, s.stream, s.t, s.values.data(), on_window);
  fe->Finish(spec.spec, on_window);
  return out;
}

void ExpectSameFeatures(const std::vector<WindowPrediction>& batch,
                        const std::vector<std::pair<std::uint32_t, std::vector<double>>>& fe, const std::string& what) {
  ASSERT_EQ(batch.size(), fe.size()) << what;
  for (std::size_t i = 0; i < batch.size(); ++i) {
    ASSERT_EQ(batch[i].window, fe[i].first) << what;
    ASSERT_EQ(batch[i].features.size(), fe[i].second.size());
    for (std::size_t f = 0; f < fe[i].second.size(); ++f) {
      const double a = batch[i].features[f], b = fe[i].second[f];
      ASSERT_TRUE(SameBits(a, b) || (std::isnan(a) && std::isnan(b)))
          << what << " window " << batch[i].window << " feature " << f << ": " << a << " vs " << b;
    }
  }
}

TEST_F(RecipeRuntime, TrainsSavesLoadsAndPredictsTheSame) {
  WriteDataset();
  const std::string text = RecipeText("w_{run}.csv", "");
  const RecipeModel model = TrainRecipeModel(text, "rt.toml", dir_, {});
  ASSERT_EQ(model.views.size(), 2U);  // an optional stream: full and required
  EXPECT_EQ(model.views[0].name, "full");
  EXPECT_EQ(model.views[0].training_runs, 4U);
  EXPECT_EQ(model.views[1].training_runs, 6U);
  EXPECT_NEAR(model.stream_rate_hz[0], 8.0, 1e-9);
  EXPECT_NEAR(model.stream_rate_hz[1], 40.0, 1e-9);
  const fs::path path = dir_ / "m.model";
  SaveRecipeModel(path, model);
  const RecipeModel loaded = LoadRecipeModel(path);
  EXPECT_EQ(loaded.classes(), model.classes());
  EXPECT_EQ(loaded.plan().names(), model.plan().names());
  EXPECT_EQ(RecipeModelToJson(loaded), RecipeModelToJson(model));
  // Prediction on a new recording of class B with both streams.
  Write("new/B/w_09.csv", Wheel(1, 9, 15));
  Write("new/B/i_09.csv", Imu(1, 0, 15));
  const RunInfo run = FindRecording(loaded, {(dir_ / "new" / "B").string()});
  EXPECT_EQ(run.label, 1);  // the folder names the class: truth known
  const auto a = PredictRecording(model, run, true);
  const auto b = PredictRecording(loaded, run, true);
  ExpectSameWindows(a.windows, b.windows, "saved and loaded");
  EXPECT_GT(a.windows.size(), 40U);
  EXPECT_EQ(a.view_windows[0], a.windows.size());
  EXPECT_GT(static_cast<double>(a.correct), 0.8 * static_cast<double>(a.labelled));
  // A finite sample so large that a window's sums overflow: refused naming the run, its files and the window.
  {
    std::string huge = Wheel(1, 3, 6);
    huge.replace(huge.find('\n', huge.find('\n') + 1) + 1, 0, "0.0625,1e200,1\n");
    Write("new/C/w_11.csv", huge);
    try {
      (void)PredictRecording(loaded, FindRecording(loaded, {(dir_ / "new" / "C").string()}));
      ADD_FAILURE() << "a window with overflowing sums was classified";
    } catch (const DataError& e) {
      EXPECT_NE(std::string(e.what()).find("w_11.csv"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("the window from 0 s"), std::string::npos) << e.what();
    }
  }
  // By stream=file pairs, a file name that fits the pattern gives the run id.
  const RunInfo pairs = FindRecording(loaded, {"w=" + (dir_ / "new/B/w_09.csv").string()});
  EXPECT_EQ(pairs.id, "09");
  EXPECT_FALSE(pairs.files[1].has_value());
}

TEST_F(RecipeRuntime, EveryWindowHasACalibratedPValueAndFarGroundIsFlagged) {
  WriteDataset();
  const RecipeModel model = TrainRecipeModel(RecipeText("w_{run}.csv", ""), "rt.toml", dir_, {});
  for (const auto& v : model.views) {
    ASSERT_TRUE(v.unknown.has_value()) << v.name << ": " << v.unknown_note;
    // Cross-conformal: every training window of the view scored once, by a model without its run.
    EXPECT_EQ(v.unknown->calibration_windows(), v.training_windows) << v.name;
  }
  // Known ground (class A, a new run): p-values spread over (0, 1]; ground far from both classes
  // (a current 20 times larger): every window below alpha once the smoothing has filled.
  Write("new/A/w_07.csv", Wheel(0, 7, 15));
  Write("new/A/i_07.csv", Imu(0, 0, 15));
  const auto known = PredictRecording(model, FindRecording(model, {(dir_ / "new" / "A").string()}));
  std::string far = "time,c,v\n";
  for (int i = 0; i * 0.125 <= 15.0; ++i) far += fmt::format("{},{},{}\n", i * 0.125, 20.0 * std::sin(9.0 * i), 3.0);
  Write("new/x/w_08.csv", far);
  Write("new/x/i_08.csv", Imu(0, 0, 15));
  const auto unknown = PredictRecording(model, FindRecording(model, {(dir_ / "new" / "x").string()}));
  std::size_t flagged_known = 0;
  for (const auto& w : known.windows) {
    ASSERT_GT(w.p_value, 0.0);
    ASSERT_LE(w.p_value, 1.0);
    EXPECT_EQ(w.unknown, w.p_value < 0.01);
    flagged_known += w.unknown ? 1 : 0;
  }
  EXPECT_LT(flagged_known, known.windows.size() / 4);
  const double floor_p = 1.0 / static_cast<double>(model.views[0].unknown->calibration_windows() + 1);
  for (const auto& w : unknown.windows) {
    EXPECT_TRUE(w.unknown) << "window " << w.window << " p " << w.p_value;
    EXPECT_DOUBLE_EQ(w.p_value, floor_p);  // beyond every calibration score
  }
  // Off in the recipe: no score, and the reason is kept.
  const RecipeModel off =
      TrainRecipeModel(RecipeText("w_{run}.csv", "") + "\n[unknown]\nenabled = false\n", "rt.toml", dir_, {});
  EXPECT_FALSE(off.views[0].unknown.has_value());
  EXPECT_NE(off.views[0].unknown_note.find("unknown.enabled = false"), std::string::npos);
  EXPECT_TRUE(
      std::isnan(PredictRecording(off, FindRecording(off, {(dir_ / "new" / "A").string()})).windows[0].p_value));
}

TEST_F(RecipeRuntime, ANewTerrainIsLearnedFromARecordingAndForgottenAgain) {
  WriteDataset();
  RecipeModel model = TrainRecipeModel(RecipeText("w_{run}.csv", ""), "rt.toml", dir_, {});
  // Terrain C: a current of its own (label 2 of the fixture's signal), two runs.
  for (int run = 0; run < 2; ++run) {
    Write(fmt::format("field/C/w_{:02}.csv", run), Wheel(2, run, 20));
    Write(fmt::format("field/C/i_{:02}.csv", run), Imu(2, 0, 20));
  }
  const auto c0 = FindRunsIn(model.recipe(), dir_ / "field" / "C");
  ASSERT_EQ(c0.size(), 2U);
  EXPECT_EQ(FindRecording(model, {"w=" + (dir_ / "field/C/w_01.csv").string()}).label, -1);  // no class C yet
  Write("new/A/w_07.csv", Wheel(0, 7, 15));
  Write("new/A/i_07.csv", Imu(0, 0, 15));
  const RunInfo a_run = FindRecording(model, {(dir_ / "new" / "A").string()});
  const auto a_before = PredictRecording(model, a_run);

  const LearnReport rep = LearnClass(model, "C", c0[0], 10.0);
  EXPECT_EQ(model.classes(), (std::vector<std::string>{"A", "B", "C"}));
  EXPECT_EQ(model.learned_classes(), 1U);
  ASSERT_EQ(rep.view_windows.size(), 2U);
  EXPECT_GT(rep.view_windows[0], 20U);  // 10 s at a 0.25 s hop
  EXPECT_LE(rep.view_windows[0], 40U);
  for (const auto& v : model.views) {
    EXPECT_EQ(v.classifier->NumClasses(), 3U);
    EXPECT_EQ(v.priors.size(), 3U);
    EXPECT_EQ(v.unknown->num_classes(), 3U);
  }
  // Its other run is recognised as C; known ground stays known.
  const auto c1 = PredictRecording(model, c0[1]);
  std::size_t as_c = 0;
  for (const auto& w : c1.windows) as_c += w.label == 2 ? 1 : 0;
  EXPECT_GT(as_c, c1.windows.size() * 8 / 10) << as_c << " of " << c1.windows.size();
  const auto a_after = PredictRecording(model, a_run);
  EXPECT_GE(a_after.correct + 2, a_before.correct);
  // The file keeps it: the same windows, bit for bit, after a save and a load; the folder C is truth.
  const fs::path path = dir_ / "learned.model";
  SaveRecipeModel(path, model);
  const RecipeModel loaded = LoadRecipeModel(path);
  EXPECT_EQ(loaded.classes(), model.classes());
  EXPECT_EQ(RecipeModelToJson(loaded)["learned_classes"], nlohmann::json::array({"C"}));
  ExpectSameWindows(PredictRecording(model, c0[1], true).windows, PredictRecording(loaded, c0[1], true).windows,
                    "learned, saved and loaded");
  EXPECT_EQ(FindRecording(loaded, {"w=" + (dir_ / "field/C/w_01.csv").string()}).label, 2);

  // Refusals name the problem.
  EXPECT_THROW(LearnClass(model, "C", c0[0], std::nullopt), std::invalid_argument);    // has it already
  EXPECT_THROW(LearnClass(model, "a b", c0[0], std::nullopt), std::invalid_argument);  // not a name
  EXPECT_THROW(ForgetClass(model, "A"), std::invalid_argument);                        // the recipe's own
  EXPECT_THROW(ForgetClass(model, "Z"), std::invalid_argument);                        // no such class

  const LearnReport gone = ForgetClass(model, "C");
  EXPECT_TRUE(gone.forgot);
  EXPECT_EQ(model.classes(), (std::vector<std::string>{"A", "B"}));
  for (const auto& v : model.views) {
    EXPECT_EQ(v.classifier->NumClasses(), 2U);
    EXPECT_EQ(v.unknown->num_classes(), 2U);
  }
  for (const auto& w : PredictRecording(model, c0[1]).windows) EXPECT_LT(w.label, 2);
  SaveRecipeModel(path, model);
  EXPECT_EQ(LoadRecipeModel(path).classes(), model.classes());

  // kNN and naive Bayes take the class without refitting the others.
  for (const std::string kind : {"knn", "gaussian_nb"}) {
    RecipeTrainOptions o;
    o.model_type = kind;
    RecipeModel m = TrainRecipeModel(RecipeText("w_{run}.csv", ""), "rt.toml", dir_, o);
    const auto r = LearnClass(m, "C", c0[0], std::nullopt);
    EXPECT_NE(r.how[0].find("incrementally"), std::string::npos) << kind << ": " << r.how[0];
  }
  // Without the reservoir (the unknown score off) there is nothing to refit from: refused.
  RecipeModel off =
      TrainRecipeModel(RecipeText("w_{run}.csv", "") + "\n[unknown]\nenabled = false\n", "rt.toml", dir_, {});
  try {
    (void)LearnClass(off, "C", c0[0], std::nullopt);
    ADD_FAILURE() << "learned without a reservoir";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("unknown.enabled"), std::string::npos) << e.what();
  }
}

TEST_F(RecipeRuntime, EveryDamagedByteOfTheModelFileIsRefusedNamingIt) {
  WriteDataset();
  RecipeTrainOptions o;
  o.model_type = "gaussian_nb";  // a small file (few reference windows): every byte is flipped
  const RecipeModel model =
      TrainRecipeModel(RecipeText("w_{run}.csv", "") + "\n[unknown]\nreference_windows = 4\n", "rt.toml", dir_, o);
  ASSERT_TRUE(model.views[0].unknown.has_value());
  const fs::path path = dir_ / "m.model";
  SaveRecipeModel(path, model);
  std::ifstream in(path, std::ios::binary);
  const std::string image((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  ASSERT_GT(image.size(), 1000U);
  std::size_t refused = 0;
  for (std::size_t at = 0; at < image.size(); ++at) {
    std::string damaged = image;
    damaged[at] = static_cast<char>(damaged[at] ^ 0x20);
    try {
      (void)RecipeModelFromJson(io::ParseModelFile(damaged, kRecipeModelKind, "dmg.model"), "dmg.model");
      ADD_FAILURE() << "byte " << at << " flipped was accepted";
    } catch (const io::ModelFileError& e) {
      ASSERT_NE(std::string(e.what()).find("dmg.model"), std::string::npos) << e.what();
      ++refused;
    }
  }
  EXPECT_EQ(refused, image.size());
  for (const std::size_t keep : {std::size_t{0}, std::size_t{10}, image.size() / 2, image.size() - 1}) {
    EXPECT_THROW((void)io::ParseModelFile(image.substr(0, keep), kRecipeModelKind, "cut.model"), io::ModelFileError);
  }
  // A payload edited consistently (checksum recomputed) is still checked field by field.
  auto payload = RecipeModelToJson(model);
  payload["views"][0]["columns"][0] = 999;
  EXPECT_THROW((void)RecipeModelFromJson(payload, "edited.model"), io::ModelFileError);
  payload = RecipeModelToJson(model);
  payload["recipe_text"] = payload["recipe_text"].get<std::string>() + "\n[extra]\n";
  EXPECT_THROW((void)RecipeModelFromJson(payload, "edited.model"), io::ModelFileError);
  payload = RecipeModelToJson(model);
  payload["views"][0]["priors"][0] = 0.9;
  EXPECT_THROW((void)RecipeModelFromJson(payload, "edited.model"), io::ModelFileError);
}

TEST_F(RecipeRuntime, LiveEqualsBatchBitForBitWithALateGappyOptionalStream) {
  WriteDataset();
  const RecipeModel model = TrainRecipeModel(RecipeText("w_{run}.csv", ""), "rt.toml", dir_, {});
  // The IMU starts 2 s late, has a 3 s hole and ends 4 s early: windows switch views.
  Write("new/x/w_01.csv", Wheel(0, 5, 30));
  Write("new/x/i_01.csv", Imu(0, 2.0, 26.0, 10.0, 13.0));
  const RunInfo run = FindRecording(model, {(dir_ / "new" / "x").string()});
  EXPECT_EQ(run.label, -1);  // "x" is no class
  const auto batch = PredictRecording(model, run, true);
  std::size_t required = 0;
  for (const auto& w : batch.windows) required += w.view == 1 ? 1 : 0;
  EXPECT_GT(required, 10U);
  EXPECT_GT(batch.windows.size() - required, 30U);
  EXPECT_EQ(batch.labelled, 0U);
  ExpectSameWindows(batch.windows, Replay(model, run), "late, gappy, short IMU");
  ExpectSameFeatures(batch.windows, FrontEndWindows(model, run), "heap-free front end: late, gappy, short IMU");
  // Without the optional stream at all: the required view only, the same in both paths.
  RunInfo wheel_only = run;
  wheel_only.files[1].reset();
  const auto b2 = PredictRecording(model, wheel_only, true);
  EXPECT_EQ(b2.view_windows[0], 0U);
  ExpectSameWindows(b2.windows, Replay(model, wheel_only), "wheel only");
  ExpectSameFeatures(b2.windows, FrontEndWindows(model, wheel_only), "heap-free front end: wheel only");
}

// The heap-free front end's Check is the one guard of an exported spec: every index into its
// tables, every channel a block or a derived program reads, and every program's stack are bounded.
// Each corruption below, alone, is refused; the spec as exported passes.
TEST_F(RecipeRuntime, TheFrontEndRefusesASpecThatPointsOutsideItself) {
  WriteDataset();
  const RecipeModel model = TrainRecipeModel(RecipeText("w_{run}.csv", ""), "rt.toml", dir_, {});
  OwnedRecipeFrontEndSpec owned;
  MakeRecipeFrontEndSpec(model, RecipeLiveConfig{}, owned);
  ASSERT_TRUE(TestFrontEnd::Check(owned.spec).has_value());
  ASSERT_EQ(owned.derived.size(), 2U);
  ASSERT_EQ(owned.blocks.size(), 4U);  // stats, stats, bands, correlations
  struct Copy {
    std::vector<features::RecipeStreamInfo> streams;
    std::vector<features::RecipeDerivedInfo> derived;
    std::vector<features::RecipeInstr> program;
    std::vector<features::RecipeBlockInfo> blocks;
    std::vector<std::uint16_t> block_channels, pairs;
    std::vector<std::uint32_t> feature_streams;
  };
  const auto refused = [&](const std::string& what, const std::function<void(Copy&)>& damage) {
    Copy c{owned.streams,        owned.derived, owned.program,        owned.blocks,
           owned.block_channels, owned.pairs,   owned.feature_streams};
    damage(c);
    features::RecipeFrontEndSpec s = owned.spec;
    s.streams = c.streams;
    s.derived = c.derived;
    s.program = c.program;
    s.blocks = c.blocks;
    s.block_channels = c.block_channels;
    s.pairs = c.pairs;
    s.feature_streams = c.feature_streams;
    const auto r = TestFrontEnd::Check(s);
    EXPECT_FALSE(r.has_value()) << what;
    if (!r) {
      EXPECT_EQ(std::string(r.error().message).rfind("recipe front end: ", 0), 0U) << r.error().message;
    }
  };
  refused("stream channels out of order", [](Copy& c) { c.streams[1].first_channel = 0; });
  refused("a block channel past the list", [](Copy& c) { c.blocks[2].channels += 1; });
  refused("a block reads no channel", [&](Copy& c) { c.block_channels[0] = owned.spec.num_channels; });
  refused("stats past the list", [](Copy& c) { c.blocks[1].first_stat = 60000; });
  refused("bands past the list", [](Copy& c) { c.blocks[2].bands = 3; });
  refused("a pair past the list", [](Copy& c) { c.blocks[3].first_pair = 1; });
  refused("a pair reads no channel", [&](Copy& c) { c.pairs[1] = owned.spec.num_channels; });
  refused("fewer features than the blocks make", [](Copy& c) { c.feature_streams.pop_back(); });
  refused("a program past the code", [](Copy& c) { c.derived[1].instrs += 1; });
  refused("a program reads itself", [&](Copy& c) {
    for (auto& in : c.program) {
      if (in.op == features::RecipeOp::kChannel) in.channel = owned.spec.num_stream_channels;  // p, the first derived
    }
  });
  refused("a program pops an empty stack",
          [](Copy& c) { c.program[c.derived[0].first_instr].op = features::RecipeOp::kMul; });
  refused("a program leaves two values",
          [](Copy& c) { c.program[c.derived[0].first_instr + 2].op = features::RecipeOp::kConst; });
  refused("an unknown instruction", [](Copy& c) { c.program[0].op = static_cast<features::RecipeOp>(200); });
  refused("an unknown block kind", [](Copy& c) { c.blocks[0].kind = static_cast<features::RecipeBlockKind>(9); });
}

// Strides and contacts ([segments]) are cut by one segmenter in batch prediction, live and in the
// heap-free front end the firmware runs: the same segments, features and probabilities bit for bit,
// over a late, gappy optional stream too.
TEST_F(RecipeRuntime, StridesAndContactsAreTheSameInBatchLiveAndTheFrontEnd) {
  WriteDataset();
  const std::string windows = "[windows]\nlength_s = 1.0\nhop_s = 0.25\n";
  const std::vector<std::pair<std::string, std::string>> kinds = {
      {"strides",
       "[segments]\ntype = \"strides\"\nchannel = \"c\"\non = 0.5\noff = -0.5\nmin_s = 1.0\nmax_s = 8.0\nwarmup = 0\n"
       "steady_tolerance = 1.0\n"},
      {"contacts",
       "[segments]\ntype = \"contacts\"\nchannel = \"c\"\non = 0.8\noff = 0.3\nmin_s = 0.2\nmax_s = 4.0\nmargin_s = "
       "0.25\n"}};
  for (const auto& [kind, table] : kinds) {
    SCOPED_TRACE(kind);
    std::string text = RecipeText("w_{run}.csv", "");
    text.replace(text.find(windows), windows.size(), table);
    text.replace(text.find("partition_s = 4.0"), 17, "partition_s = 10.0");
    text.replace(text.find("nfft = 32"), 9, "nfft = 256");  // at least the longest segment
    // The descriptor curves inside each segment (the foot-force features) in every path too.
    text.replace(text.find("[model]"), 7,
                 "[[features]]\nchannels = [\"c\", \"ax\"]\ncurves = [\"rms\", \"wl\", \"var\"]\nwindow_s = 0.5\n"
                 "points = 5\n[model]");
    const RecipeModel model = TrainRecipeModel(text, "rt.toml", dir_, {});
    Write("new/x/w_01.csv", Wheel(1, 5, 30));
    Write("new/x/i_01.csv", Imu(1, 2.0, 26.0, 10.0, 13.0));
    const RunInfo run = FindRecording(model, {(dir_ / "new" / "x").string()});
    const auto batch = PredictRecording(model, run, true);
    EXPECT_GT(batch.windows.size(), 5U);
    std::size_t required = 0;
    for (const auto& w : batch.windows) {
      required += w.view == 1 ? 1 : 0;
      EXPECT_LE(w.end_s - w.start_s, model.recipe().window_s);
      EXPECT_GT(w.end_s - w.start_s, 0.1);
    }
    EXPECT_GT(required, 0U);  // the IMU's hole and its late start and early end switch views
    ExpectSameWindows(batch.windows, Replay(model, run), kind);
    ExpectSameFeatures(batch.windows, FrontEndWindows(model, run), "heap-free front end: " + kind);
    // A spec whose curve block points past its descriptors, or asks for one point, is refused.
    OwnedRecipeFrontEndSpec spec;
    MakeRecipeFrontEndSpec(model, RecipeLiveConfig{}, spec);
    ASSERT_EQ(spec.blocks.back().kind, features::RecipeBlockKind::kCurves);
    std::vector<features::RecipeBlockInfo> blocks = spec.blocks;
    features::RecipeFrontEndSpec bad = spec.spec;
    bad.blocks = blocks;
    blocks.back().curves = 4;  // 3 are there
    EXPECT_FALSE(TestFrontEnd::Check(bad).has_value());
    blocks.back().curves = 3;
    blocks.back().curve_points = 1;
    EXPECT_FALSE(TestFrontEnd::Check(bad).has_value());
    blocks.back().curve_points = 5;
    EXPECT_TRUE(TestFrontEnd::Check(bad).has_value());
  }
}

TEST_F(RecipeRuntime, RecordingLayoutsTimeUnitsFoldersPerRunTrailingDelimiters) {
  // Nanosecond integer times, a folder per run, rows ending in a delimiter.
  for (int label = 0; label < 2; ++label) {
    for (int run = 0; run < 2; ++run) {
      const std::string cls = label == 0 ? "A" : "B";
      Write(fmt::format("{}/session_{:02}/wheels.csv", cls, run), Wheel(label, run, 12, 1e-9, true));
      Write(fmt::format("{}/session_{:02}/imu.csv", cls, run), Imu(label, 0, 12));
    }
  }
  const std::string text = RecipeText("{run}/wheels.csv", "time_unit = \"ns\"\ntrailing_delimiter = true");
  const Recipe recipe = ParseRecipe(text, "layouts.toml");
  const auto runs = DiscoverRuns(recipe, dir_);
  ASSERT_EQ(runs.size(), 4U);
  EXPECT_EQ(runs[0].name, "A/session_00");
  const RunSignals sig = LoadRun(recipe, runs[0]);
  EXPECT_NEAR(sig.streams[0].measured_rate_hz, 8.0, 1e-6);
  const RecipeModel model = TrainRecipeModel(text, "layouts.toml", dir_, {});
  // The run's own folder is a recording to predict on; its parent names the class.
  const RunInfo one = FindRecording(model, {(dir_ / "B" / "session_01").string()});
  EXPECT_EQ(one.label, 1);
  const auto p = PredictRecording(model, one, true);
  EXPECT_GT(p.windows.size(), 20U);
  ExpectSameWindows(p.windows, Replay(model, one), "ns, folder per run, trailing delimiter");
  // Without the recipe keys the same files are refused with a message that says what to set.
  const Recipe plain = ParseRecipe(RecipeText("{run}/wheels.csv", "time_unit = \"ns\""), "plain.toml");
  try {
    (void)LoadRun(plain, runs[0]);
    ADD_FAILURE() << "trailing delimiters were accepted";
  } catch (const DataError& e) {
    EXPECT_NE(std::string(e.what()).find("trailing_delimiter = true"), std::string::npos) << e.what();
  }
  const Recipe seconds = ParseRecipe(RecipeText("{run}/wheels.csv", "trailing_delimiter = true"), "seconds.toml");
  try {
    (void)LoadRun(seconds, runs[0]);
    ADD_FAILURE() << "nanoseconds read as seconds were accepted";
  } catch (const DataError& e) {
    EXPECT_NE(std::string(e.what()).find("read in seconds"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("time_unit"), std::string::npos) << e.what();
  }
  // A file without a header row is refused, not read as if its first row named the columns.
  {
    std::string headless = Wheel(0, 0, 12);
    headless.erase(0, headless.find('\n') + 1);
    Write("B/session_09/wheels.csv", headless);
    Write("B/session_09/imu.csv", Imu(1, 0, 12));
    const Recipe plain_units =
        ParseRecipe(RecipeText("{run}/wheels.csv", "time_unit = \"ns\"\ntrailing_delimiter = true"), "h.toml");
    try {
      (void)LoadRun(plain_units, FindRunsIn(plain_units, dir_ / "B" / "session_09").at(0));
      ADD_FAILURE() << "a file without a header was read";
    } catch (const DataError& e) {
      EXPECT_NE(std::string(e.what()).find("without a header row needs its columns named in the recipe"),
                std::string::npos)
          << e.what();
    }
    fs::remove_all(dir_ / "B" / "session_09");
  }
  EXPECT_THROW((void)ParseRecipe(RecipeText("{run}/../w.csv", ""), "bad.toml"), RecipeError);
  EXPECT_THROW((void)ParseRecipe(RecipeText("a/b/{run}.csv", ""), "bad.toml"), RecipeError);
  EXPECT_THROW((void)ParseRecipe(RecipeText("w_{run}.csv", "time_unit = \"min\""), "bad.toml"), RecipeError);
}

/// `text` (a comma-separated file with a header) as another logger writes it.
std::string Rewritten(const std::string& text, const std::string& delimiter, bool bom, bool comments,
                      bool drop_header) {
  std::string out = bom ? "\xEF\xBB\xBF" : "";
  if (comments) out += "# logger v2.1, robot 7\n\n";
  std::size_t pos = 0;
  bool first = true;
  while (pos < text.size()) {
    const std::size_t nl = text.find('\n', pos);
    std::string line = text.substr(pos, nl - pos);
    pos = nl == std::string::npos ? text.size() : nl + 1;
    if (first && drop_header) {
      first = false;
      continue;
    }
    first = false;
    std::string row;
    for (const char c : line) row += c == ',' ? delimiter : std::string(1, c);
    out += (delimiter == " " ? "  " : "") + row + "\n";
  }
  return out;
}

TEST_F(RecipeRuntime, OtherLoggersLayoutsReadAsTheSameSamples) {
  // The same samples as a comma-separated file with a header, and as other loggers write them: a
  // byte-order mark, '#' comments and blank lines, ';' / tab / runs-of-blanks separators, no
  // header row (the recipe names the columns). Each layout loads exactly the same signals, and its
  // files replayed through the live parser give exactly predict's windows.
  struct Layout {
    std::string name, delimiter, keys;
    bool bom, comments, drop_header;
  };
  const std::vector<Layout> layouts = {
      {"semicolon, BOM, comments", ";", "delimiter = \";\"", true, true, false},
      {"tab", "\t", "delimiter = \"\\t\"", false, false, false},
      {"blanks", " ", "delimiter = \"whitespace\"", false, true, false},
      {"no header", ",", "columns = [\"time\", \"c\", \"v\"]", false, false, true},
  };
  WriteDataset();
  const std::string plain_text = RecipeText("w_{run}.csv", "");
  const Recipe plain = ParseRecipe(plain_text, "plain.toml");
  const auto plain_runs = DiscoverRuns(plain, dir_);
  std::vector<RunSignals> expected;
  for (const auto& run : plain_runs) expected.push_back(LoadRun(plain, run));
  for (const auto& layout : layouts) {
    SCOPED_TRACE(layout.name);
    const fs::path copy = dir_ / "layout";
    fs::remove_all(copy);
    for (const auto& run : plain_runs) {
      for (std::size_t s = 0; s < run.files.size(); ++s) {
        if (!run.files[s]) continue;
        std::ifstream in(*run.files[s]);
        const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
        fs::create_directories(copy / run.folder);
        // Only the wheel stream changes layout; the IMU stays as it is.
        std::ofstream(copy / run.folder / run.files[s]->filename())
            << (s == 0 ? Rewritten(text, layout.delimiter, layout.bom, layout.comments, layout.drop_header) : text);
      }
    }
    const std::string text = RecipeText("w_{run}.csv", layout.keys);
    const Recipe recipe = ParseRecipe(text, "layout.toml");
    const auto runs = DiscoverRuns(recipe, copy);
    ASSERT_EQ(runs.size(), plain_runs.size());
    for (std::size_t r = 0; r < runs.size(); ++r) {
      const RunSignals sig = LoadRun(recipe, runs[r]);
      EXPECT_EQ(sig.channels, expected[r].channels) << runs[r].name;
      EXPECT_EQ(sig.valid, expected[r].valid) << runs[r].name;
    }
    const RecipeModel model = TrainRecipeModel(text, "layout.toml", copy, {});
    const auto p = PredictRecording(model, runs[1], true);
    EXPECT_GT(p.windows.size(), 20U);
    ExpectSameWindows(p.windows, Replay(model, runs[1]), layout.name);
  }
  // The wrong separator is named: a semicolon file read at ','.
  {
    const fs::path semi = dir_ / "semi";
    fs::create_directories(semi / "A");
    std::ofstream(semi / "A" / "w_00.csv") << Rewritten(Wheel(0, 0, 4), ";", false, false, false);
    try {
      (void)LoadRun(plain, FindRunsIn(plain, semi / "A").at(0));
      ADD_FAILURE() << "a ';' file was read at ','";
    } catch (const DataError& e) {
      EXPECT_NE(std::string(e.what()).find("set streams.w.delimiter"), std::string::npos) << e.what();
    }
  }
  // A recipe's columns over a file that has a header: the header row is named as the cause.
  {
    const Recipe named = ParseRecipe(RecipeText("w_{run}.csv", "columns = [\"time\", \"c\", \"v\"]"), "n.toml");
    try {
      (void)LoadRun(named, plain_runs.at(0));
      ADD_FAILURE() << "a header row was read as data";
    } catch (const DataError& e) {
      EXPECT_NE(std::string(e.what()).find("the file has a header row"), std::string::npos) << e.what();
    }
  }
  // Recipe mistakes are refused where they are written.
  EXPECT_THROW((void)ParseRecipe(RecipeText("w_{run}.csv", "delimiter = \":\""), "d.toml"), RecipeError);
  EXPECT_THROW((void)ParseRecipe(RecipeText("w_{run}.csv", "columns = [\"time\", \"c\"]"), "c.toml"), RecipeError);
  EXPECT_THROW((void)ParseRecipe(RecipeText("w_{run}.csv", "columns = [\"time\", \"c\", \"c\", \"v\"]"), "c.toml"),
               RecipeError);
  EXPECT_THROW(
      (void)ParseRecipe(RecipeText("w_{run}.csv", "delimiter = \"whitespace\"\ntrailing_delimiter = true"), "w.toml"),
      RecipeError);
}

TEST_F(RecipeRuntime, MissingCellsAreRefusedOrTheirRowsSkippedAndCounted) {
  // A logger that writes NaN, an empty cell or "NA" where a sample was lost. By default the file is
  // refused naming the cell and the key; with missing = "skip_row" the row is dropped, counted, and
  // the clock samples across the hole follow the gap rule; predict and the live replay agree.
  WriteDataset();
  std::string wheel = Wheel(1, 2, 20);
  std::vector<std::string> lines;
  for (std::size_t pos = 0; pos < wheel.size();) {
    const std::size_t nl = wheel.find('\n', pos);
    lines.push_back(wheel.substr(pos, nl - pos));
    pos = nl + 1;
  }
  // Row k is line k + 1 (the header is line 1).
  const auto blank_cell = [&](std::size_t line, std::size_t field, const std::string& with) {
    std::vector<std::string> f;
    std::size_t pos = 0;
    for (;;) {
      const std::size_t c = lines[line - 1].find(',', pos);
      f.push_back(lines[line - 1].substr(pos, c - pos));
      if (c == std::string::npos) break;
      pos = c + 1;
    }
    f[field] = with;
    lines[line - 1] = fmt::format("{}", fmt::join(f, ","));
  };
  blank_cell(11, 1, "NaN");  // one row: inside the gap rule, interpolated over
  blank_cell(41, 2, "");     // four rows in a row: a gap of 5 periods, its clock samples invalid
  blank_cell(42, 1, "NA");
  blank_cell(43, 2, "nan");
  blank_cell(44, 0, "null");
  std::string damaged;
  for (const auto& l : lines) damaged += l + "\n";
  Write("B/w_02.csv", damaged);
  const std::string refuse_text = RecipeText("w_{run}.csv", "");
  const Recipe refuse = ParseRecipe(refuse_text, "r.toml");
  const RunInfo run = FindRunsIn(refuse, dir_ / "B").at(2);
  try {
    (void)LoadRun(refuse, run);
    ADD_FAILURE() << "a NaN cell was read";
  } catch (const DataError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("w_02.csv:11: column c: NaN is not a finite value"), std::string::npos) << m;
    EXPECT_NE(m.find("missing = \"skip_row\""), std::string::npos) << m;
  }
  const std::string text = RecipeText("w_{run}.csv", "missing = \"skip_row\"");
  const Recipe skip = ParseRecipe(text, "s.toml");
  const RunSignals sig = LoadRun(skip, run);
  EXPECT_EQ(sig.streams[0].skipped_rows, 5U);
  EXPECT_EQ(sig.streams[0].gaps, 1U);  // the four rows in a row; the single row is one interval of 2 periods
  const RecipeModel model = TrainRecipeModel(text, "s.toml", dir_, {});
  const auto p = PredictRecording(model, run, true);
  EXPECT_EQ(p.skipped_rows, 5U);
  EXPECT_GT(p.skipped_invalid, 0U);
  ExpectSameWindows(p.windows, Replay(model, run), "rows with missing cells");
  // Garbage is still garbage: a cell that is neither a number nor a missing value refuses the file.
  blank_cell(60, 1, "12..5");
  damaged.clear();
  for (const auto& l : lines) damaged += l + "\n";
  Write("B/w_02.csv", damaged);
  try {
    (void)LoadRun(skip, run);
    ADD_FAILURE() << "garbage was skipped as a missing value";
  } catch (const DataError& e) {
    EXPECT_NE(std::string(e.what()).find(":60: column c: \"12..5\" is not a number"), std::string::npos) << e.what();
  }
}

TEST_F(RecipeRuntime, LiveInputPolicyCountsEveryDroppedSample) {
  WriteDataset();
  const RecipeModel model = TrainRecipeModel(RecipeText("w_{run}.csv", ""), "rt.toml", dir_, {});
  RecipeLiveRecognizer live(model, RecipeLiveConfig{});
  std::vector<LiveRecord> out;
  const std::vector<double> wv{1.0, 1.0}, iv{0.5};
  live.EndStream(1, out);  // no IMU: the required view
  for (int i = 0; i < 80; ++i) {
    ASSERT_EQ(live.Step(0, i * 0.125, wv, out), RecipeLiveRecognizer::Verdict::kAccepted);
  }
  EXPECT_EQ(live.Step(0, 9.875, wv, out), RecipeLiveRecognizer::Verdict::kDuplicate);
  EXPECT_EQ(live.Step(0, 9.0, wv, out), RecipeLiveRecognizer::Verdict::kNotIncreasing);
  const double nan = std::nan("");
  EXPECT_EQ(live.Step(0, 10.0, std::vector<double>{nan, 1.0}, out), RecipeLiveRecognizer::Verdict::kNonFinite);
  EXPECT_EQ(live.Step(0, INFINITY, wv, out), RecipeLiveRecognizer::Verdict::kNonFinite);
  EXPECT_EQ(live.Step(1, 10.0, iv, out), RecipeLiveRecognizer::Verdict::kAfterEnd);
  const std::size_t windows_before = live.counters().windows;
  EXPECT_GT(windows_before, 20U);
  // A clock jump (a reboot): the clock restarts, announced.
  EXPECT_EQ(live.Step(0, 5000.0, wv, out), RecipeLiveRecognizer::Verdict::kAccepted);
  EXPECT_EQ(live.counters().clock_resets, 1U);
  EXPECT_TRUE(
      std::any_of(out.begin(), out.end(), [](const LiveRecord& r) { return r.kind == LiveRecord::Kind::kClockReset; }));
  const auto& sc = live.stream_counters()[0];
  EXPECT_EQ(sc.samples, 81U);
  EXPECT_EQ(sc.duplicate, 1U);
  EXPECT_EQ(sc.not_increasing, 1U);
  EXPECT_EQ(sc.non_finite, 2U);
  EXPECT_EQ(live.stream_counters()[1].after_end, 1U);
  // The line parser: wrong field counts, numbers, unknown streams, header lines.
  RecipeLineParser shared(model.recipe(), std::nullopt);
  EXPECT_EQ(shared.Parse("w,0.5,1,2").status, RecipeLineParser::Status::kSample);
  EXPECT_EQ(shared.Parse("w,0.5,1").problem, RecipeLineParser::Result::Problem::kFieldCount);
  EXPECT_EQ(shared.Parse("zz,0.5,1,2").problem, RecipeLineParser::Result::Problem::kUnknownStream);
  EXPECT_EQ(shared.Parse("w,0.5,x,2").problem, RecipeLineParser::Result::Problem::kNotANumber);
  EXPECT_EQ(shared.Parse("w,0.5,nan,2").problem, RecipeLineParser::Result::Problem::kNonFinite);
  EXPECT_EQ(shared.Parse("# comment").status, RecipeLineParser::Status::kSkipped);
  RecipeLineParser own(model.recipe(), 0);
  EXPECT_EQ(own.Parse("v,junk,time,c").status, RecipeLineParser::Status::kHeader);
  const auto r = own.Parse("2,9,0.25,3");
  ASSERT_EQ(r.status, RecipeLineParser::Status::kSample);
  EXPECT_EQ(r.time_s, 0.25);
  EXPECT_EQ(r.values[0], 3.0);  // c
  EXPECT_EQ(r.values[1], 2.0);  // v
}

TEST_F(RecipeRuntime, ExportsTheFrontEndAndModelOrRefusesByName) {
  WriteDataset();
  Write("new/x/w_01.csv", Wheel(0, 5, 30));
  Write("new/x/i_01.csv", Imu(0, 2.0, 26.0, 10.0, 13.0));
  for (const char* kind : {"random_forest", "gaussian_nb", "knn", "svm"}) {
    RecipeTrainOptions o;
    o.model_type = kind;
    const RecipeModel model = TrainRecipeModel(RecipeText("w_{run}.csv", ""), "rt.toml", dir_, o);
    const fs::path path = dir_ / fmt::format("{}.model", kind);
    SaveRecipeModel(path, model);
    McuExportOptions eo;
    eo.input = dir_ / "new" / "x";
    const McuExport e = ExportModelForMcu(path, eo);
    EXPECT_NE(e.header.find("inline constexpr std::size_t kNumViews = 2;"), std::string::npos) << kind;
    EXPECT_NE(e.header.find("struct State {"), std::string::npos) << kind;
    EXPECT_NE(e.header.find(fmt::format("kStateRamBytes = {};", e.state_ram_bytes)), std::string::npos) << kind;
    // The host lines are the live recognizer's windows on the same samples: as many as batch has.
    const auto batch = PredictRecording(model, FindRecording(model, {eo.input.string()}));
    const auto windows = static_cast<std::size_t>(std::count(e.host_output.begin(), e.host_output.end(), '\n')) - 1;
    EXPECT_EQ(windows, batch.windows.size()) << kind;
    EXPECT_NE(e.host_output.find(fmt::format("done {}", batch.windows.size())), std::string::npos) << kind;
  }
  RecipeTrainOptions mlp;
  mlp.model_type = "logistic_regression";
  const RecipeModel lr = TrainRecipeModel(RecipeText("w_{run}.csv", ""), "rt.toml", dir_, mlp);
  SaveRecipeModel(dir_ / "lr.model", lr);
  try {
    (void)ExportModelForMcu(dir_ / "lr.model", {});
    ADD_FAILURE() << "a logistic regression was exported";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("logistic_regression classifier has no microcontroller export"),
              std::string::npos)
        << e.what();
    EXPECT_NE(std::string(e.what()).find("lr.model"), std::string::npos) << e.what();
  }
}

fs::path BorealDir() {
  return fs::path(UNDERFOOT_FIXTURE_DIR) / ".." / ".." / ".." / "shared" / "data" / "borealtc_husky";
}

TEST(RecipeRuntimeBorealTc, StreamingTheRecordedFilesEqualsBatchBitForBit) {
  const fs::path data = BorealDir();
  if (!fs::is_directory(data)) GTEST_SKIP() << data << " is not there (../shared beside the clone)";
  std::ifstream in(fs::path(UNDERFOOT_FIXTURE_DIR) / ".." / ".." / "recipes" / "borealtc.toml");
  std::stringstream text;
  text << in.rdbuf();
  RecipeTrainOptions o;
  o.quick = true;
  const RecipeModel model = TrainRecipeModel(text.str(), "recipes/borealtc.toml", data, o);
  ASSERT_EQ(model.views.size(), 2U);
  std::size_t checked = 0;
  for (const auto& folder : {"MIXED", "ICE", "SNOW"}) {
    for (const auto& run : FindRunsIn(model.recipe(), data / folder)) {
      if (checked >= 4 && std::string(folder) != "MIXED") break;
      const auto batch = PredictRecording(model, run, true);
      ASSERT_FALSE(batch.windows.empty());
      ExpectSameWindows(batch.windows, Replay(model, run), run.name);
      ExpectSameFeatures(batch.windows, FrontEndWindows(model, run), "heap-free front end: " + run.name);
      ++checked;
      if (std::string(folder) == "MIXED") {
        EXPECT_GT(batch.labelled, 4000U);      // the per-sample terrain column gives the truth
        EXPECT_EQ(batch.view_windows[0], 0U);  // no IMU file in the shared copy
      }
      if (std::string(folder) != "MIXED" && checked >= 3) break;
    }
  }
  EXPECT_GE(checked, 3U);
}

}  // namespace
}  // namespace underfoot::pipelines
