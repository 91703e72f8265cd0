#include "underfoot/eval/foot_force_eval.hpp"

#include <gtest/gtest.h>

#include "underfoot/core/random.hpp"
#include "underfoot/eval/html_report.hpp"

namespace underfoot::eval {
namespace {

// Three classes, two trials each; descriptor features are class-mean + noise. RMS separates all
// three; WL separates only class 2 from the others.
FootForceStrides MakeStrides(std::size_t per_trial) {
  FootForceStrides s;
  s.classes = {"foam", "hard_smooth_wood", "carpet"};
  s.dim = 2;
  s.points = 2;
  core::SplitMix64 rng(3);
  for (int c = 0; c < 3; ++c) {
    for (int trial = 0; trial < 2; ++trial) {
      for (std::size_t i = 0; i < per_trial; ++i) {
        s.labels.push_back(c);
        s.trials.push_back(trial);
        s.stride_lengths.push_back(76);
        for (std::size_t d = 0; d < features::kNumDescriptors; ++d) {
          const double centre =
              d == static_cast<std::size_t>(features::Descriptor::kWaveformLength) ? (c == 2 ? 10.0 : 0.0) : 10.0 * c;
          for (std::size_t j = 0; j < s.dim; ++j) s.features[d].push_back(centre + rng.Uniform());
        }
      }
    }
  }
  return s;
}

FootForceProtocol SmallProtocol() {
  FootForceProtocol p;
  p.binary_train_per_class = 20;
  p.binary_test_per_class = 10;
  p.multi_train_per_class = 20;
  p.multi_test_per_class = 5;
  return p;
}

TEST(FootForceEval, ShapesAndValuesOnSeparableData) {
  const auto e = EvaluateFootForce(MakeStrides(30), SmallProtocol());
  // (a): 2 negatives x 4 descriptors x 6 k.
  ASSERT_EQ(e.binary.size(), 2U * 4U * 6U);
  for (const auto& b : e.binary) {
    EXPECT_EQ(b.counts.tp + b.counts.fn, 10U);
    EXPECT_EQ(b.counts.tn + b.counts.fp, 10U);
    if (b.descriptor == features::Descriptor::kRms) {
      EXPECT_DOUBLE_EQ(b.counts.Accuracy(), 1.0);
    }
  }
  // wood (class 1) vs foam (class 0) by WL: both centred at 0, so WL is at chance-ish, not perfect.
  bool wl_imperfect = false;
  for (const auto& b : e.binary) {
    if (b.descriptor == features::Descriptor::kWaveformLength && b.negative == "foam")
      wl_imperfect |= b.counts.Accuracy() < 0.9;
  }
  EXPECT_TRUE(wl_imperfect);
  EXPECT_DOUBLE_EQ(e.Find("rms").confusion.MeanDiagonalAccuracy(), 1.0);
  EXPECT_LT(e.Find("wl").confusion.MeanDiagonalAccuracy(), 0.9);
  EXPECT_DOUBLE_EQ(e.Find("wl").confusion.RowNormalised(2, 2), 1.0);
  EXPECT_EQ(e.Find("fused").confusion.Total(), 15U);
  EXPECT_DOUBLE_EQ(e.Find("online_rms").confusion.MeanDiagonalAccuracy(), 1.0);
  ASSERT_EQ(e.multi_accuracy_by_k.size(), 4U);
  EXPECT_EQ(e.multi_accuracy_by_k[0].size(), 6U);
  // Class means for the report: class 2's RMS curve near 20.5.
  EXPECT_NEAR(e.class_mean_curves[0][2][0], 20.5, 0.2);
  const auto j = FootForceEvaluationToJson(e);
  EXPECT_EQ(j["multiclass"]["fused"]["confusion_counts"].size(), 3U);
  const auto text = FormatFootForceTables(e);
  EXPECT_NE(text.find("(a) Binary one-vs-one"), std::string::npos);
  EXPECT_NE(text.find("(c) Fused descriptor"), std::string::npos);
  const auto html = RenderFootForceReport(e, {});
  EXPECT_NE(html.find("<svg class=\"heatmap\""), std::string::npos);
  EXPECT_EQ(html.find("<script"), std::string::npos);
  EXPECT_EQ(html.find("http://"), std::string::npos);
}

TEST(FootForceEval, NotEnoughStridesIsAClearError) {
  try {
    EvaluateFootForce(MakeStrides(8), SmallProtocol());
    FAIL() << "no error";
  } catch (const std::invalid_argument& ex) {
    EXPECT_NE(std::string(ex.what()).find("has 8 training strides"), std::string::npos) << ex.what();
  }
}

// A k larger than the training set (the kNN asserts k <= rows only in debug builds) and more
// surfaces than the kNN's vote arrays hold are refused, not evaluated into garbage.
TEST(FootForceEval, KAboveTheTrainingRowsOrTooManySurfacesAreClearErrors) {
  const auto error_of = [](const FootForceStrides& s, const FootForceProtocol& p) -> std::string {
    try {
      (void)EvaluateFootForce(s, p);
    } catch (const std::invalid_argument& e) {
      return e.what();
    }
    return "";
  };
  auto p = SmallProtocol();
  p.ks = {3, 50};  // one-vs-one pairs train on 2 x 20 strides
  EXPECT_NE(error_of(MakeStrides(30), p).find("k = 50 exceeds the 40 training strides of the one-vs-one pair"),
            std::string::npos)
      << error_of(MakeStrides(30), p);
  p = SmallProtocol();
  p.binary_train_per_class = 25;
  p.multi_train_per_class = 15;  // one-vs-all trains on 3 x 15 strides
  p.multi_k = 46;
  EXPECT_NE(error_of(MakeStrides(30), p).find("k = 46 exceeds the 45 training strides of the one-vs-all protocol"),
            std::string::npos)
      << error_of(MakeStrides(30), p);
  FootForceStrides many = MakeStrides(30);
  for (int c = 3; c < 33; ++c) many.classes.push_back("surface" + std::to_string(c));
  EXPECT_EQ(error_of(many, SmallProtocol()), "evaluate: 33 surfaces, the kNN takes at most 32");
}

TEST(FootForceEval, MissingPositiveSurfaceIsAClearError) {
  auto p = SmallProtocol();
  p.positive = "ice";
  EXPECT_THROW(EvaluateFootForce(MakeStrides(30), p), std::invalid_argument);
}

TEST(FootForceEval, SingleTrialIsSplitInTimeWithANote) {
  auto s = MakeStrides(30);
  for (auto& t : s.trials) t = 0;
  const auto e = EvaluateFootForce(s, SmallProtocol());
  EXPECT_FALSE(e.notes.empty());
}

}  // namespace
}  // namespace underfoot::eval
