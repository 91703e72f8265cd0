#include "underfoot/pipelines/foot_force.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "underfoot/io/model_file.hpp"

namespace underfoot::pipelines {
namespace {

using features::Descriptor;

class FootForcePipeline : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    SimulatedWalkPlan plan;  // the default simulated walk of `underfoot evaluate`
    recording_ = new io::FootForceRecording(SimulateFootForceRecording(plan));
    strides_ = new eval::FootForceStrides(ExtractFootForceStrides(*recording_, DefaultFootForceFeatures()));
  }
  static void TearDownTestSuite() {
    delete recording_;
    delete strides_;
  }
  static io::FootForceRecording* recording_;
  static eval::FootForceStrides* strides_;
};
io::FootForceRecording* FootForcePipeline::recording_ = nullptr;
eval::FootForceStrides* FootForcePipeline::strides_ = nullptr;

TEST_F(FootForcePipeline, SegmentsTheExpectedNumberOfSteadyStrides) {
  // Per surface: 160 + 110 steady strides simulated; onset segmentation finds nearly all of them.
  for (std::size_t c = 0; c < 5; ++c) {
    const auto n =
        static_cast<std::size_t>(std::count(strides_->labels.begin(), strides_->labels.end(), static_cast<int>(c)));
    EXPECT_GE(n, 255U) << strides_->classes[c];
    EXPECT_LE(n, 272U) << strides_->classes[c];
  }
  for (const auto len : strides_->stride_lengths) {
    EXPECT_GE(len, 60U);
    EXPECT_LE(len, 92U);
  }
}

// What the issue must show: on the default simulated walk, fused beats the best single
// descriptor, and single descriptors are far from perfect (honest difficulty).
TEST_F(FootForcePipeline, FusedBeatsBestSingleDescriptorOnDefaultWalk) {
  const auto e = eval::EvaluateFootForce(*strides_, eval::FootForceProtocol{});
  double best = 0.0;
  for (const auto d : features::kPublishedDescriptors) {
    const double a = e.Find(std::string(features::DescriptorName(d))).confusion.MeanDiagonalAccuracy();
    EXPECT_LT(a, 0.95) << features::DescriptorName(d) << " alone should not be near-perfect";
    best = std::max(best, a);
  }
  const double fused = e.Find("fused").confusion.MeanDiagonalAccuracy();
  EXPECT_GT(fused, best);
}

TEST_F(FootForcePipeline, ModelRoundTripGivesIdenticalRecognitions) {
  const auto model =
      TrainFootForceModel(*strides_, DefaultFootForceFeatures(),
                          {features::kPublishedDescriptors.begin(), features::kPublishedDescriptors.end()}, 150);
  EXPECT_EQ(model.training_strides, 750U);
  const auto path =
      std::filesystem::temp_directory_path() / ("underfoot_pipeline_test_" + std::to_string(::getpid()) + ".model");
  SaveFootForceModel(path, model);
  const auto loaded = LoadFootForceModel(path);
  std::filesystem::remove(path);
  FootForceRecognizer a(model), b(loaded);
  std::size_t recognised = 0, correct = 0;
  for (const auto& trial : recording_->trials) {
    if (trial.trial != 1) continue;
    a.Reset();
    b.Reset();
    for (const auto& row : trial.rows) {
      const auto ra = a.Step(row.left, row.right);
      const auto rb = b.Step(row.left, row.right);
      ASSERT_EQ(ra.has_value(), rb.has_value());
      if (!ra) continue;
      ++recognised;
      ASSERT_EQ(ra->label, rb->label);
      for (std::size_t c = 0; c < 5; ++c) ASSERT_DOUBLE_EQ(ra->probabilities[c], rb->probabilities[c]);
      correct += model.classes[static_cast<std::size_t>(ra->label)] == trial.label;
    }
  }
  EXPECT_GT(recognised, 500U);
  // Chance is 20 %; the online recognizer must be well above it.
  EXPECT_GT(static_cast<double>(correct) / static_cast<double>(recognised), 0.5);
}

std::string ModelImage(const FootForceModel& m) {
  const auto path =
      std::filesystem::temp_directory_path() / ("underfoot_pipeline_img_" + std::to_string(::getpid()) + ".model");
  SaveFootForceModel(path, m);
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  std::filesystem::remove(path);
  return s.str();
}

TEST_F(FootForcePipeline, InconsistentModelContentIsRefusedNamingTheField) {
  const auto model = TrainFootForceModel(*strides_, DefaultFootForceFeatures(), {Descriptor::kRms}, 150);
  auto j = FootForceModelToJson(model);
  j["references"]["rms"][2].erase(0);  // one value short
  try {
    FootForceModelFromJson(j, "x.model");
    FAIL() << "no error";
  } catch (const io::ModelFileError& e) {
    EXPECT_STREQ(e.what(), "x.model: field 'references.rms[2]': has 39 values, expected 40");
  }
  j = FootForceModelToJson(model);
  j["features"]["window_length"] = 1;
  EXPECT_THROW(FootForceModelFromJson(j, "x.model"), io::ModelFileError);
  j = FootForceModelToJson(model);
  j["recognizer"]["descriptors"] = {"rmse"};
  EXPECT_THROW(FootForceModelFromJson(j, "x.model"), io::ModelFileError);
  j = FootForceModelToJson(model);
  j.erase("classes");
  try {
    FootForceModelFromJson(j, "x.model");
    FAIL() << "no error";
  } catch (const io::ModelFileError& e) {
    EXPECT_STREQ(e.what(), "x.model: field 'classes': missing");
  }
  // Found by fuzz_model_file: a float or huge number in an integer field was cast (undefined
  // behaviour); a missing 'features' or a non-object 'training' escaped as a JSON exception.
  j = FootForceModelToJson(model);
  j["features"]["window_length"] = 1e30;
  try {
    FootForceModelFromJson(j, "x.model");
    FAIL() << "no error";
  } catch (const io::ModelFileError& e) {
    EXPECT_NE(std::string(e.what()).find("x.model: field 'features.window_length': expected an integer in 0.."),
              std::string::npos)
        << e.what();
  }
  j = FootForceModelToJson(model);
  j["features"]["window_length"] = 38.0;
  EXPECT_THROW(FootForceModelFromJson(j, "x.model"), io::ModelFileError);
  j = FootForceModelToJson(model);
  j.erase("features");
  EXPECT_THROW(FootForceModelFromJson(j, "x.model"), io::ModelFileError);
  j = FootForceModelToJson(model);
  j["training"] = 3;
  EXPECT_THROW(FootForceModelFromJson(j, "x.model"), io::ModelFileError);
  // The saved image itself round-trips through the envelope.
  EXPECT_NO_THROW(io::ParseModelFile(ModelImage(model), "foot_force", "x"));
}

// Every byte of a small real model file, replaced by its complement and by each single-bit flip
// (9 damaged files per byte), and every truncation: each one is refused by the loader with a
// ModelFileError naming the file; none loads as a model (docs/stream.md, bad-input policy).
TEST_F(FootForcePipeline, EveryDamagedByteOfAModelFileIsRefused) {
  const auto model = TrainFootForceModel(*strides_, DefaultFootForceFeatures(), {Descriptor::kRms}, 150);
  const std::string image = ModelImage(model);
  ASSERT_LT(image.size(), 8000U) << "the test wants a small model file";
  const auto refused = [](const std::string& damaged, std::string& why) {
    try {
      (void)FootForceModelFromJson(io::ParseModelFile(damaged, "foot_force", "x.model"), "x.model");
    } catch (const io::ModelFileError& e) {
      why = e.what();
      return why.rfind("x.model: ", 0) == 0;
    }
    return false;
  };
  std::string why;
  std::size_t checked = 0, in_header = 0;
  const std::size_t header_end = image.find('\n');
  for (std::size_t i = 0; i < image.size(); ++i) {
    for (const unsigned flip : {0xFFU, 0x01U, 0x02U, 0x04U, 0x08U, 0x10U, 0x20U, 0x40U, 0x80U}) {
      std::string damaged = image;
      damaged[i] = static_cast<char>(static_cast<unsigned char>(damaged[i]) ^ flip);
      ASSERT_TRUE(refused(damaged, why)) << "byte " << i << " xor " << flip << " was not refused: " << why;
      ++checked;
      in_header += i <= header_end;
    }
  }
  for (std::size_t n = 0; n < image.size(); ++n)
    ASSERT_TRUE(refused(image.substr(0, n), why)) << "truncated to " << n << " bytes";
  EXPECT_EQ(checked, 9 * image.size());
  EXPECT_GT(in_header, 9U * 30U);  // the header's bytes were among them
  // And the undamaged image loads.
  EXPECT_NO_THROW((void)FootForceModelFromJson(io::ParseModelFile(image, "foot_force", "x.model"), "x.model"));
}

}  // namespace
}  // namespace underfoot::pipelines
