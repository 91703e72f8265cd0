// The recipe evaluation end to end on a small synthetic dataset with per-sample labels
// (dataset.label = "column"): windows take the label of their last sample, unlabelled stretches
// are not scored, grouped folds keep runs apart, and the export lists every window.
#include "underfoot/pipelines/recipe_eval.hpp"

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "underfoot/core/random.hpp"

namespace underfoot::pipelines {
namespace {
namespace fs = std::filesystem;

const char* const kRecipe = R"toml(recipe_version = 1
name = "synthetic"
[dataset]
label = "column"
label_column = "surface"
classes = ["soft", "hard"]
[streams.w]
file = "run_{run}.csv"
time_column = "t"
channels = ["cur", "vel"]
[clock]
rate_hz = 20
method = "hold"
[derived]
cps = "cur / max(abs(vel), 0.1)"
[windows]
length_s = 1.0
hop_s = 0.5
[[features]]
channels = ["cur", "cps"]
stats = ["mean", "std"]
[model]
type = "gaussian_nb"
[smoothing]
type = "ema"
alpha = 0.5
[evaluation]
folds = 3
partition_s = 5.0
)toml";

TEST(RecipeEvaluation, PerSampleLabelsFromAColumn) {
  const fs::path dir = fs::temp_directory_path() / fmt::format("underfoot_recipe_eval_{}", ::getpid());
  fs::remove_all(dir);
  fs::create_directories(dir);
  // Six runs of 60 s at 20 Hz: soft for 28 s, 4 s unlabelled, hard for 28 s (or the other way).
  // The current is what a motor would draw: more on the soft surface; noise from a seeded source.
  core::SplitMix64 rng(5);
  const auto noise = [&] { return (static_cast<double>(rng.Next() >> 11) / 9007199254740992.0 - 0.5) * 0.4; };
  for (int r = 0; r < 6; ++r) {
    std::ofstream out(dir / fmt::format("run_{:02d}.csv", r));
    out << "surface,vel,t,cur\n";
    for (int i = 0; i < 1200; ++i) {
      const double t = i * 0.05;
      const bool first = t < 28.0, gap = t >= 28.0 && t < 32.0;
      const bool soft = (r % 2 == 0) ? first : !first && !gap;
      const char* label = gap ? "" : soft ? "soft" : "hard";
      const double vel = 0.5 + 0.05 * r;
      out << fmt::format("{},{},{},{}\n", label, vel, t, (soft ? 2.0 : 1.0) * vel + noise());
    }
  }
  const Recipe recipe = ParseRecipe(kRecipe, "synthetic.toml");
  RecipeEvalOptions o;
  o.export_windows = dir / "windows.csv";
  const RecipeEvaluation e = EvaluateRecipe(recipe, dir, o);
  ASSERT_EQ(e.runs.size(), 6U);
  EXPECT_EQ(e.runs[0].label, -1);
  ASSERT_EQ(e.views.size(), 1U);
  const auto& v = e.views[0];
  ASSERT_EQ(v.protocols.size(), 2U);
  // Windows end every 0.5 s from 0.95 s; those ending inside the 4 s gap are not scored.
  EXPECT_GT(e.dropped_unlabelled, 6U * 6U);
  EXPECT_EQ(v.windows + e.dropped_unlabelled, 6U * 12U * 9U);
  for (const auto& p : v.protocols) {
    EXPECT_GT(p.accuracy, 0.95) << p.title;  // the current separates the surfaces well
    EXPECT_EQ(p.confusion.Total(), v.windows);
    EXPECT_GT(p.confusion.Support(0), v.windows / 3);
    EXPECT_GT(p.confusion.Support(1), v.windows / 3);
  }
  EXPECT_EQ(v.Find("b")->runs_in_train_and_test, 0U);
  EXPECT_GT(v.Find("a")->runs_in_train_and_test, 0U);
  std::ifstream in(dir / "windows.csv");
  std::string line;
  std::size_t rows = 0;
  std::getline(in, line);
  EXPECT_EQ(line,
            "run,label,partition,start_s,end_s,all_streams,fold_a_full,fold_b_full,fold_a_required,fold_b_required,"
            "cur.mean,cur.std,cps.mean,cps.std");
  while (std::getline(in, line)) ++rows;
  EXPECT_EQ(rows, v.windows);
  // The same evaluation with the RBF SVM (--model svm).
  RecipeEvalOptions svm_options;
  svm_options.model_type = "svm";
  const RecipeEvaluation s = EvaluateRecipe(recipe, dir, svm_options);
  EXPECT_NE(s.model.find("RBF SVM"), std::string::npos) << s.model;
  ASSERT_EQ(s.views.size(), 1U);
  for (const auto& p : s.views[0].protocols) EXPECT_GT(p.accuracy, 0.95) << p.title;
  svm_options.model_type = "boosting";
  EXPECT_THROW(EvaluateRecipe(recipe, dir, svm_options), std::invalid_argument);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace underfoot::pipelines
