// Recipe data: runs found by file pattern, columns by header name in any order, rates measured,
// linear resampling as np.interp, gaps, derived channels, clear errors; the streaming windower
// gives exactly the batch features.
#include "underfoot/pipelines/recipe_data.hpp"

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <typeinfo>

#include "underfoot/core/random.hpp"
#include "underfoot/pipelines/recipe.hpp"
#include "underfoot/pipelines/recipe_features.hpp"

namespace underfoot::pipelines {
namespace {
namespace fs = std::filesystem;

const char* const kRecipe = R"toml(recipe_version = 1
name = "t"
[dataset]
label = "folder"
classes = ["A", "B"]
[streams.w]
file = "w_{run}.csv"
time_column = "time"
channels = ["c", "v"]
rate_hz = "measure"
[streams.i]
file = "i_{run}.csv"
time_column = "t"
channels = ["ax"]
required = false
[clock]
rate_hz = 10
[derived]
p = "c * v"
[windows]
length_s = 1.0
hop_s = 0.5
[[features]]
channels = ["c", "p", "ax"]
stats = ["mean", "std", "wl", "kurtosis", "hjorth_complexity", "spectral_centroid"]
[[features]]
channels = ["ax"]
bands_hz = [[0, 2], [2, 5]]
nfft = 16
[[features]]
correlations = [["c", "ax"]]
[model]
type = "gaussian_nb"
[evaluation]
partition_s = 2.0
)toml";

class RecipeData : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / fmt::format("underfoot_recipe_data_{}", ::getpid());
    fs::remove_all(dir_);
    fs::create_directories(dir_ / "A");
    fs::create_directories(dir_ / "B");
    recipe_ = ParseRecipe(kRecipe, "t.toml");
  }
  void TearDown() override { fs::remove_all(dir_); }
  void Write(const fs::path& rel, const std::string& text) { std::ofstream(dir_ / rel) << text; }
  // Wheel stream at 4 Hz with columns in another order than the recipe, plus an ignored column.
  std::string Wheel(double seconds, double phase) {
    std::string s = "v,extra,time,c\n";
    for (int i = 0; i * 0.25 <= seconds + 1e-9; ++i) {
      const double t = i * 0.25;
      s += fmt::format("{},{},{},{}\n", 1.0 + 0.1 * i, 7, t, std::sin(t + phase));
    }
    return s;
  }
  std::string Imu(double seconds) {
    std::string s = "t,ax\n";
    for (int i = 0; i * 0.05 <= seconds + 1e-9; ++i)
      s += fmt::format("{},{}\n", i * 0.05, std::cos(3.0 * i * 0.05) + 0.01 * (i % 7));
    return s;
  }
  std::string ErrorOf(const RunInfo& run) {
    try {
      LoadRun(recipe_, run);
    } catch (const DataError& e) {
      return e.what();
    }
    return "(no error)";
  }
  fs::path dir_;
  Recipe recipe_;
};

TEST_F(RecipeData, FindsRunsAndResamplesLikeNpInterp) {
  Write("A/w_01.csv", Wheel(10, 0));
  Write("A/i_01.csv", Imu(9.5));
  Write("A/w_02.csv", Wheel(6, 1));
  Write("B/w_07.csv", Wheel(8, 2));
  Write("B/notes.txt", "ignored");
  const auto runs = DiscoverRuns(recipe_, dir_);
  ASSERT_EQ(runs.size(), 3U);
  EXPECT_EQ(runs[0].name, "A/01");
  EXPECT_EQ(runs[0].StreamsPresent(), 3U);
  EXPECT_EQ(runs[1].StreamsPresent(), 1U);
  EXPECT_EQ(runs[2].label, 1);
  const RunSignals r = LoadRun(recipe_, runs[0]);
  EXPECT_NEAR(r.streams[0].measured_rate_hz, 4.0, 1e-9);
  EXPECT_NEAR(r.streams[1].measured_rate_hz, 20.0, 1e-9);
  // The clock ends at the earlier last timestamp (9.5 s): 96 samples at 10 Hz.
  EXPECT_EQ(r.length, 96U);
  // c at t = 0.3: between samples at 0.25 and 0.5, np.interp.
  const double c25 = std::sin(0.25), c50 = std::sin(0.5);
  EXPECT_NEAR(r.channels[0][3], c25 + (c50 - c25) * (0.3 - 0.25) / 0.25, 1e-14);
  // Derived p = c * v per clock sample.
  EXPECT_DOUBLE_EQ(r.channels[3][3], r.channels[0][3] * r.channels[1][3]);
  EXPECT_EQ(std::count(r.valid.begin(), r.valid.end(), 0), 0);
  // A run without the optional stream has no ax and no derived values that need it.
  const RunSignals r2 = LoadRun(recipe_, runs[1]);
  EXPECT_TRUE(r2.channels[2].empty());
  EXPECT_FALSE(r2.channels[3].empty());
}

TEST_F(RecipeData, GapsInvalidateTheClockSamplesInside) {
  std::string s = "time,c,v\n";
  for (int i = 0; i <= 40; ++i) {
    if (i > 10 && i < 20) continue;  // no sample between 2.5 s and 5 s
    s += fmt::format("{},{},{}\n", i * 0.25, i, 1);
  }
  Write("A/w_01.csv", s);
  Write("B/w_01.csv", Wheel(5, 0));
  const auto runs = DiscoverRuns(recipe_, dir_);
  const RunSignals r = LoadRun(recipe_, runs[0]);
  EXPECT_EQ(r.streams[0].gaps, 1U);
  // Clock samples strictly inside (2.5, 5.0): 2.6 .. 4.9 s.
  std::size_t invalid = 0;
  for (std::size_t k = 0; k < r.length; ++k) {
    const bool inside = r.Time(k) > 2.5 + 1e-9 && r.Time(k) < 5.0 - 1e-9;
    EXPECT_EQ(r.valid[k] == 0, inside) << r.Time(k);
    invalid += r.valid[k] == 0 ? 1 : 0;
  }
  EXPECT_EQ(invalid, 24U);
  // No window contains an invalid sample.
  const FeaturePlan plan(recipe_);
  const auto ws = ExtractWindows(recipe_, plan, {r}, 1);
  EXPECT_GT(ws.dropped_invalid, 0U);
  for (std::size_t w = 0; w < ws.rows(); ++w) {
    for (std::size_t k = ws.start[w]; k < ws.start[w] + recipe_.window_samples; ++k) ASSERT_EQ(r.valid[k], 1);
  }
}

TEST_F(RecipeData, BadFilesGetErrorsNamingFileLineAndColumn) {
  Write("B/w_01.csv", Wheel(5, 0));
  const auto err = [&](const std::string& text) {
    Write("A/w_01.csv", text);
    return ErrorOf(DiscoverRuns(recipe_, dir_)[0]);
  };
  EXPECT_NE(err("time,c\n0,1\n0.25,2\n").find("w_01.csv:1: no column \"v\" in the header (columns: time, c)"),
            std::string::npos);
  EXPECT_NE(err("time,c,v\n0,1,1\n0.25,x1,1\n").find("w_01.csv:3: column c: \"x1\" is not a number"),
            std::string::npos);
  EXPECT_NE(err("time,c,v\n0,1,1\n0.25,nan,1\n").find("w_01.csv:3: column c: nan is not a finite value"),
            std::string::npos);
  EXPECT_NE(err("time,c,v\n0,1,1\n0.25,2,1\n0.25,3,1\n").find("w_01.csv:4: column time: time 0.25 does not increase"),
            std::string::npos);
  EXPECT_NE(err("time,c,v\n0,1,1\n0.25,2,1,5\n").find("w_01.csv:3: 4 fields where the header has 3"),
            std::string::npos);
  EXPECT_NE(err("time,c,v\n0,1,1\n0.25,2\n").find("w_01.csv:3: 2 fields where the header has 3"), std::string::npos);
  EXPECT_NE(err("time,c,v\n0,1,1\n0.25,\x01\x02,1\n").find("\"\\x01\\x02\" is not a number"), std::string::npos);
  EXPECT_NE(err("").find("w_01.csv:1: empty file"), std::string::npos);
  // A stated rate far from the measured one.
  auto recipe = ParseRecipe(
      std::string(kRecipe).replace(std::string(kRecipe).find("rate_hz = \"measure\""), 19, "rate_hz = 8"), "t.toml");
  Write("A/w_01.csv", Wheel(5, 0));
  try {
    LoadRun(recipe, DiscoverRuns(recipe, dir_)[0]);
    ADD_FAILURE() << "a 4 Hz file passed as 8 Hz";
  } catch (const DataError& e) {
    EXPECT_NE(std::string(e.what()).find(
                  "measured rate 4 Hz differs from streams.w.rate_hz = 8 by more than 5 % (t.toml:10)"),
              std::string::npos)
        << e.what();
  }
  fs::remove(dir_ / "B" / "w_01.csv");
  EXPECT_THROW(DiscoverRuns(recipe_, dir_), DataError);  // class B has no run
}

// Issue 20: a column named twice is ambiguous; refused with file:line:column and the name.
TEST_F(RecipeData, DuplicateHeaderColumnsAreRefused) {
  Write("B/w_01.csv", Wheel(5, 0));
  Write("A/w_01.csv", "time,c,v,c\n0,1,1,1\n0.25,2,1,1\n");
  const std::string e = ErrorOf(DiscoverRuns(recipe_, dir_)[0]);
  EXPECT_NE(e.find("w_01.csv:1:10: column 'c' appears twice in the header (first at column 6)"), std::string::npos)
      << e;
  // An ignored column named twice is refused too (the file is ambiguous whatever the recipe reads).
  Write("A/w_01.csv", "time,c,v,x,x\n0,1,1,1,1\n0.25,2,1,1,1\n");
  EXPECT_NE(ErrorOf(DiscoverRuns(recipe_, dir_)[0])
                .find("w_01.csv:1:12: column 'x' appears twice in the header (first at column 10)"),
            std::string::npos);
}

// Issue 20: the clock of a run is bounded by the run's input (docs/recipes.md, Bounds), so a time
// column that jumps, or a huge clock rate, is refused naming the run and clock.rate_hz, not allocated.
TEST_F(RecipeData, ClockSamplesPerRunAreBoundedByTheInput) {
  Write("A/w_01.csv", "v,extra,time,c\n1,7,0,0\n1,7,0.25,0\n1,7,0.5,0\n1,7,0.75,0\n1,7,1,0\n1,7,200000,0\n");
  Write("B/w_01.csv", Wheel(5, 0));
  const std::string e = ErrorOf(DiscoverRuns(recipe_, dir_)[0]);
  EXPECT_NE(
      e.find(
          "run A/01: its streams overlap for 200000 s, which at clock.rate_hz = 10 Hz is 2e+06 clock samples; at most "
          "1000000 are allowed (max(1000000, 64 x the run's 6 input samples)) (t.toml:17: clock.rate_hz"),
      std::string::npos)
      << e;
  // Just inside the bound loads (an hour of one 4 Hz file, 36001 clock samples, is far inside).
  Write("A/w_01.csv", Wheel(3600, 0));
  EXPECT_EQ(LoadRun(recipe_, DiscoverRuns(recipe_, dir_)[0]).length, 36001U);
}

// Issue 20: names found from files pass the one name rule; paths built from the data folder and
// names stay inside the data folder.
TEST_F(RecipeData, DiscoveredNamesAndPathsStayInsideTheDataFolder) {
  Write("A/w_01.csv", Wheel(5, 0));
  Write("B/w_01.csv", Wheel(5, 0));
  ASSERT_EQ(DiscoverRuns(recipe_, dir_).size(), 2U);
  // A run id longer than a name may be.
  const std::string long_id(200, 'r');
  Write("A/w_" + long_id + ".csv", Wheel(5, 0));
  try {
    (void)DiscoverRuns(recipe_, dir_);
    ADD_FAILURE() << "a 200-byte run name was accepted";
  } catch (const DataError& e) {
    EXPECT_NE(std::string(e.what()).find("run name '"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("is 200 bytes long"), std::string::npos) << e.what();
  }
  fs::remove(dir_ / "A" / ("w_" + long_id + ".csv"));
  // A folder name that leads out (only reachable through the API: recipes refuse it when read).
  try {
    (void)FindRun(recipe_, dir_ / "A", "..", "01");
    ADD_FAILURE() << "a run outside the data folder was found";
  } catch (const DataError& e) {
    EXPECT_NE(std::string(e.what()).find("outside the data folder"), std::string::npos) << e.what();
  }
  // A symbolic link inside --data is the dataset owner's layout (a class folder on another disk):
  // followed, to a folder or a file outside it.
  const fs::path outside = dir_.string() + "_outside";
  fs::remove_all(outside);
  fs::create_directories(outside);
  std::ofstream(outside / "w_01.csv") << Wheel(5, 0);
  fs::remove_all(dir_ / "B");
  fs::create_directory_symlink(outside, dir_ / "B");
  EXPECT_EQ(DiscoverRuns(recipe_, dir_).size(), 2U);
  fs::remove(dir_ / "B");
  fs::create_directories(dir_ / "B");
  fs::create_symlink(outside / "w_01.csv", dir_ / "B" / "w_01.csv");
  EXPECT_EQ(DiscoverRuns(recipe_, dir_).size(), 2U);
  fs::remove_all(outside);
}

TEST_F(RecipeData, DamagedFilesGiveADataErrorNeverAnotherFailure) {
  // 400 seeded mutations of a valid stream file: each loads (then every window's features are
  // finite) or is refused with a DataError naming the file; nothing else escapes.
  Write("B/w_01.csv", Wheel(5, 0));
  const std::string good = Wheel(12, 0.3);
  core::SplitMix64 rng(21);
  const std::string alphabet = ",.-+eE0123456789\n\r xnaif\x00\xff";
  std::size_t refused = 0;
  const FeaturePlan plan(recipe_);
  for (int trial = 0; trial < 400; ++trial) {
    std::string t = good;
    for (std::size_t e = 0, n = 1 + rng.UniformIndex(5); e < n; ++e) {
      const std::size_t at = rng.UniformIndex(t.size());
      if (rng.UniformIndex(2) == 0) {
        t[at] = alphabet[rng.UniformIndex(alphabet.size())];
      } else {
        t.erase(at, 1 + rng.UniformIndex(30));
      }
    }
    Write("A/w_01.csv", t);
    try {
      const auto run = LoadRun(recipe_, DiscoverRuns(recipe_, dir_)[0]);
      const auto ws = ExtractWindows(recipe_, plan, {run}, 1);
      for (const double v : ws.features) {
        if (!std::isnan(v)) {
          ASSERT_TRUE(std::isfinite(v));  // NaN only for the missing IMU stream
        }
      }
    } catch (const DataError& e) {
      ++refused;
      ASSERT_NE(std::string(e.what()).find("w_01"), std::string::npos) << e.what();
    } catch (const std::exception& e) {
      FAIL() << "mutation " << trial << " escaped as " << typeid(e).name() << ": " << e.what();
    }
  }
  EXPECT_GT(refused, 200U);
}

TEST_F(RecipeData, StreamingWindowerEqualsBatchFeaturesBitForBit) {
  Write("A/w_01.csv", Wheel(30, 0));
  Write("A/i_01.csv", Imu(30));
  Write("B/w_01.csv", Wheel(5, 0));
  const auto run = LoadRun(recipe_, DiscoverRuns(recipe_, dir_)[0]);
  // One partition covering the whole run: batch windows every hop, as the streamer emits them.
  Recipe whole = recipe_;
  whole.partition_samples = run.length;
  const FeaturePlan plan(whole);
  const auto ws = ExtractWindows(whole, plan, {run}, 2);
  ASSERT_GT(ws.rows(), 50U);
  WindowStreamer streamer(whole, plan, run.streams_present);
  std::vector<double> sample(whole.channel_names.size()), f(plan.size());
  std::size_t w = 0;
  for (std::size_t k = 0; k < run.length; ++k) {
    for (std::size_t c = 0; c < sample.size(); ++c) sample[c] = run.channels[c].empty() ? 0.0 : run.channels[c][k];
    if (!streamer.Step(sample, run.valid[k] != 0, f)) continue;
    ASSERT_LT(w, ws.rows());
    EXPECT_EQ(ws.start[w] + whole.window_samples - 1, k);
    const auto batch = ws.Row(w);
    for (std::size_t j = 0; j < plan.size(); ++j)
      ASSERT_EQ(std::memcmp(&batch[j], &f[j], sizeof(double)), 0) << plan.names()[j];
    ++w;
  }
  EXPECT_EQ(w, ws.rows());
  // Contacts of c (a sine) with their margins: the streamer cuts the segments batch cuts.
  std::string text = kRecipe;
  text.replace(text.find("[windows]\nlength_s = 1.0\nhop_s = 0.5\n"), 36,
               "[segments]\ntype = \"contacts\"\nchannel = \"c\"\non = 0.7\noff = 0.2\nmin_s = 1.0\nmax_s = 3.0\n"
               "margin_s = 0.5\n");
  text.replace(text.find("nfft = 16"), 9, "nfft = 64");
  text.replace(text.find("partition_s = 2.0"), 17, "partition_s = 100.0");
  const Recipe contacts = ParseRecipe(text, "contacts.toml");
  const FeaturePlan cplan(contacts);
  const auto cs = ExtractWindows(contacts, cplan, {LoadRun(contacts, DiscoverRuns(contacts, dir_)[0])}, 1);
  ASSERT_GE(cs.rows(), 4U);  // one contact every 2 pi s of the 30 s
  WindowStreamer cstreamer(contacts, cplan, run.streams_present);
  std::vector<double> cf(cplan.size());
  w = 0;
  for (std::size_t k = 0; k < run.length; ++k) {
    for (std::size_t c = 0; c < sample.size(); ++c) sample[c] = run.channels[c].empty() ? 0.0 : run.channels[c][k];
    if (!cstreamer.Step(sample, run.valid[k] != 0, cf)) continue;
    ASSERT_LT(w, cs.rows());
    EXPECT_EQ(cs.start[w] + cs.length[w] - 1, k);
    // By hand: c crosses 0.7 upwards at clock sample 8 (t = 0.8 s) and first falls to <= 0.2 at 30
    // (t = 3.0 s), so the first contact is 8..29 and its segment 3..34; the later ones differ by a
    // sample with the sine's phase on the clock.
    if (w == 0) {
      EXPECT_EQ(cs.start[w], 3U);
      EXPECT_EQ(cs.length[w], 22U + 2 * 5U);
    }
    EXPECT_NEAR(static_cast<double>(cs.length[w]), 32.0, 1.0) << "start " << cs.start[w];
    const auto batch = cs.Row(w);
    for (std::size_t j = 0; j < cplan.size(); ++j)
      ASSERT_EQ(std::memcmp(&batch[j], &cf[j], sizeof(double)), 0) << cplan.names()[j];
    ++w;
  }
  EXPECT_EQ(w, cs.rows());
  EXPECT_EQ(plan.names()[0], "c.mean");
  EXPECT_EQ(plan.names()[18], "ax.band_0_2");
  EXPECT_EQ(plan.names().back(), "corr.c.ax");
  // Features of a missing stream are NaN and left out of that stream set's columns.
  EXPECT_EQ(plan.Columns(1U).size(), 12U);
}

}  // namespace
}  // namespace underfoot::pipelines
