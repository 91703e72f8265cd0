// `underfoot export` (pipelines/mcu_export.hpp): the foot-force header's exact values and state
// size, the host output on an input, the affine-size assumption behind the exported RAM of the
// other kinds, and the refusals (damaged files, kinds without an export, misplaced options).
#include "underfoot/pipelines/mcu_export.hpp"

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>

#include "underfoot/core/random.hpp"
#include "underfoot/features/compact_stride_features.hpp"
#include "underfoot/io/classifier_file.hpp"
#include "underfoot/io/foot_force_csv.hpp"
#include "underfoot/io/model_file.hpp"
#include "underfoot/models/surface_membership.hpp"
#include "underfoot/models/temporal_smoothing.hpp"
#include "underfoot/models/train/classifier.hpp"
#include "underfoot/models/wheel_surface_model.hpp"
#include "underfoot/pipelines/foot_force.hpp"

namespace underfoot::pipelines {
namespace {

namespace fs = std::filesystem;

fs::path Temp(const std::string& name) {
  return fs::temp_directory_path() / fmt::format("underfoot_mcu_{}_{}", ::getpid(), name);
}

class McuExportTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    SimulatedWalkPlan plan;
    plan.train_strides = 30;
    plan.test_strides = 20;
    recording_ = new io::FootForceRecording(SimulateFootForceRecording(plan));
    const auto strides = ExtractFootForceStrides(*recording_, DefaultFootForceFeatures());
    model_ = new FootForceModel(
        TrainFootForceModel(strides, DefaultFootForceFeatures(),
                            {features::kPublishedDescriptors.begin(), features::kPublishedDescriptors.end()}));
    SaveFootForceModel(Temp("ff.model"), *model_);
    io::WriteFootForceCsv(Temp("walk.csv"), *recording_);
  }
  static void TearDownTestSuite() {
    fs::remove(Temp("ff.model"));
    fs::remove(Temp("walk.csv"));
    delete recording_;
    delete model_;
  }
  static io::FootForceRecording* recording_;
  static FootForceModel* model_;
};
io::FootForceRecording* McuExportTest::recording_ = nullptr;
FootForceModel* McuExportTest::model_ = nullptr;

TEST_F(McuExportTest, FootForceHeaderHoldsTheExactValuesAndStateSize) {
  McuExportOptions o;
  const auto e = ExportModelForMcu(Temp("ff.model"), o);
  EXPECT_EQ(e.kind, "foot_force");
  // The state: the compact extractor at the model's capacities and the fused vote's generator.
  EXPECT_EQ(e.state_ram_bytes,
            features::CompactStrideFeatureExtractor<float>::StateBytes(152, 38) + sizeof(core::SplitMix64));
  EXPECT_NE(e.header.find(fmt::format("kStateRamBytes = {};", e.state_ram_bytes)), std::string::npos);
  EXPECT_NE(e.header.find("static_assert(sizeof(State) == kStateRamBytes"), std::string::npos);
  // 4 descriptors x 5 surfaces x 40 values, each as the float nearest the model's double, in hex.
  EXPECT_EQ(e.model_data_bytes, 4U * 5U * 40U * 4U + 4U * 5U * 4U);
  for (std::size_t d = 0; d < 4; ++d) {
    const float v = static_cast<float>(model_->references[d].Row(3)[17]);
    EXPECT_NE(e.header.find(fmt::format("{:a}f", v)), std::string::npos) << "descriptor " << d;
  }
  EXPECT_NE(e.header.find("\"hard_smooth_wood\""), std::string::npos);
  EXPECT_TRUE(e.input_header.empty());
  EXPECT_TRUE(e.host_output.empty());
}

TEST_F(McuExportTest, FootForceInputAndHostOutputFollowTheRecognizer) {
  McuExportOptions o;
  o.input = Temp("walk.csv");
  o.max_input = 20000;
  const auto e = ExportModelForMcu(Temp("ff.model"), o);
  EXPECT_NE(e.input_header.find("kSamples = 20000;"), std::string::npos);
  // One line per recognised stride, then "done <n>": the recognizer on the same samples.
  FootForceRecognizer rec(*model_);
  std::size_t strides = 0, i = 0;
  std::string first;
  for (const auto& t : recording_->trials)
    for (const auto& r : t.rows) {
      if (i++ >= 20000) break;
      if (const auto s = rec.Step(r.left, r.right); s && ++strides == 1)
        first = fmt::format("stride 1 sample {} label {} p", i - 1, s->label);
    }
  ASSERT_GT(strides, 50U);
  EXPECT_EQ(e.host_output.rfind(first, 0), 0U) << e.host_output.substr(0, 80);
  EXPECT_EQ(static_cast<std::size_t>(std::count(e.host_output.begin(), e.host_output.end(), '\n')), strides + 1);
  EXPECT_NE(e.host_output.find(fmt::format("done {}\n", strides)), std::string::npos);
}

TEST_F(McuExportTest, RefusesDamagedFilesOtherKindsAndMisplacedOptions) {
  // A flipped byte in the payload: the envelope's checksum names the file.
  {
    std::ifstream in(Temp("ff.model"), std::ios::binary);
    std::string image((std::istreambuf_iterator<char>(in)), {});
    image[image.size() / 2] ^= 0x01;
    std::ofstream(Temp("bad.model"), std::ios::binary) << image;
  }
  try {
    ExportModelForMcu(Temp("bad.model"), {});
    FAIL() << "a damaged model was exported";
  } catch (const io::ModelFileError& e) {
    EXPECT_NE(std::string(e.what()).find("bad.model"), std::string::npos) << e.what();
  }
  fs::remove(Temp("bad.model"));
  McuExportOptions fixed;
  fixed.fixed_point = true;
  EXPECT_THROW(ExportModelForMcu(Temp("ff.model"), fixed), std::invalid_argument);
  io::WriteModelFile(Temp("db.model"), "surface_db", nlohmann::json::object());  // no export
  try {
    ExportModelForMcu(Temp("db.model"), {});
    FAIL() << "a surface database was exported";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("has no microcontroller export"), std::string::npos) << e.what();
  }
  fs::remove(Temp("db.model"));
  McuExportOptions missing;
  missing.input = Temp("no_such_walk.csv");
  EXPECT_ANY_THROW(ExportModelForMcu(Temp("ff.model"), missing));
  EXPECT_THROW(McuTargetFromName("cortex-m7"), std::invalid_argument);
  EXPECT_EQ(McuTargetFromName("cortex-m0plus"), McuTarget::kCortexM0Plus);
}

// A classifier file with an SVM exports its support vectors, coefficients and sigmoids, and the
// host output is libsvm's on the input rows; other classifiers are refused by name.
TEST(McuExportSvm, SupportVectorsAndTheHostOutput) {
  core::SplitMix64 rng(3);
  std::vector<double> x;
  std::vector<std::int32_t> y;
  for (std::size_t r = 0; r < 90; ++r) {
    const auto c = static_cast<std::int32_t>(r % 3);
    y.push_back(c);
    x.push_back(c + 0.6 * rng.Uniform());
    x.push_back(-c + 0.6 * rng.Uniform());
  }
  models::train::SvmClassifier svm(models::train::SvmParams{.C = 3.0, .gamma = 0.5});
  svm.Fit(x, 90, 2, y, 3);
  io::SaveClassifier(Temp("svm.model"), svm);
  {
    std::ofstream csv(Temp("rows.csv"));
    csv << "a,b\n0.1,0.2\n1.2,-0.9\n2.1,-2.0\n";
  }
  McuExportOptions o;
  o.input = Temp("rows.csv");
  const auto e = ExportModelForMcu(Temp("svm.model"), o);
  EXPECT_EQ(e.kind, "svm");
  EXPECT_NE(e.header.find(fmt::format("kNumSupportVectors = {}", svm.model().NumSupportVectors())), std::string::npos);
  EXPECT_NE(e.header.find(fmt::format("{:a}f", static_cast<float>(svm.model().support_vectors[0]))), std::string::npos);
  EXPECT_NE(e.header.find("kProbA[3]"), std::string::npos);  // 3 pairs
  std::vector<double> p(3);
  const auto label = svm.PredictProba(std::vector<double>{static_cast<float>(1.2), static_cast<float>(-0.9)}, p);
  EXPECT_NE(e.host_output.find(fmt::format("row 2 label {} p", label)), std::string::npos) << e.host_output;
  EXPECT_NE(e.host_output.find("done 3\n"), std::string::npos);
  models::train::RandomForestClassifier rf(models::train::RandomForestParams{.num_trees = 3, .threads = 1});
  rf.Fit(x, 90, 2, y, 3);
  io::SaveClassifier(Temp("rf.model"), rf);
  try {
    ExportModelForMcu(Temp("rf.model"), {});
    FAIL() << "a random-forest classifier file was exported as an SVM";
  } catch (const std::invalid_argument& err) {
    EXPECT_NE(std::string(err.what()).find("a random_forest classifier has no microcontroller export"),
              std::string::npos)
        << err.what();
  }
  for (const char* f : {"svm.model", "rows.csv", "rf.model"}) fs::remove(Temp(f));
}

// The exported RAM of the impact-pad and wheel-energy states extrapolates sizeof from 1 and 2
// classes (their arrays of k 8-byte elements come first or are 8-byte aligned). Checked here for
// other k on the host, and by the static_assert in every exported header on the target.
TEST(McuExportSizes, StateSizesAreAffineInTheClassCount) {
  using models::MemoryFunction;
  const auto mf = [](std::size_t k) {
    return sizeof(MemoryFunction<1>) + (k - 1) * (sizeof(MemoryFunction<2>) - sizeof(MemoryFunction<1>));
  };
  EXPECT_EQ(mf(3), sizeof(MemoryFunction<3>));
  EXPECT_EQ(mf(10), sizeof(MemoryFunction<10>));
  EXPECT_EQ(mf(32), sizeof(MemoryFunction<32>));
  using M1 = models::SurfaceMembershipClassifier<models::HarmonicSurfaceModel, 1>;
  using M2 = models::SurfaceMembershipClassifier<models::HarmonicSurfaceModel, 2>;
  const auto sm = [](std::size_t k) { return sizeof(M1) + (k - 1) * (sizeof(M2) - sizeof(M1)); };
  EXPECT_EQ(sm(4), (sizeof(models::SurfaceMembershipClassifier<models::HarmonicSurfaceModel, 4>)));
  EXPECT_EQ(sm(16), (sizeof(models::SurfaceMembershipClassifier<models::HarmonicSurfaceModel, 16>)));
}

}  // namespace
}  // namespace underfoot::pipelines
