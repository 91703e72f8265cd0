// The contract every train::Classifier keeps (docs/models.md), run over every model: fit on a seeded
// problem, predict/predict_proba agree, save -> load gives bit-identical outputs, damaged,
// truncated and tampered files are refused naming the problem, bad input is refused naming the
// row/column, a class without rows is never predicted.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "underfoot/core/random.hpp"
#include "underfoot/io/classifier_file.hpp"
#include "underfoot/io/model_file.hpp"
#include "underfoot/models/train/classifier.hpp"

namespace underfoot::models::train {
namespace {

struct Problem {
  std::vector<double> x;
  std::vector<std::int32_t> y;
  std::size_t rows = 0, dim = 0, num_classes = 0;
};

// Gaussian-ish clusters (sum of uniforms) around per-class centres, features on different scales.
Problem MakeProblem(std::size_t rows, std::size_t dim, std::size_t fitted_classes, std::size_t num_classes,
                    std::uint64_t seed) {
  core::SplitMix64 rng(seed);
  std::vector<double> centre(fitted_classes * dim);
  for (auto& c : centre) c = 4.0 * rng.Uniform() - 2.0;
  Problem p{{}, {}, rows, dim, num_classes};
  for (std::size_t r = 0; r < rows; ++r) {
    const std::size_t c = rng.UniformIndex(fitted_classes);
    p.y.push_back(static_cast<std::int32_t>(c));
    for (std::size_t j = 0; j < dim; ++j) {
      const double noise = rng.Uniform() + rng.Uniform() + rng.Uniform() - 1.5;
      p.x.push_back((centre[c * dim + j] + noise) * static_cast<double>(j + 1));
    }
  }
  return p;
}

template <class C>
struct Traits;
template <>
struct Traits<RandomForestClassifier> {
  static ModelSpec Spec() { return RandomForestParams{.num_trees = 25, .seed = 7}; }
  static constexpr std::string_view kKind = "random_forest";
  static constexpr bool kHasImportances = true;
  // The root's left child pointing at the root itself: a cycle.
  static void Tamper(nlohmann::json& j) { j["left"][0] = 0; }
  static constexpr const char* kTamperedField = "left[0] = 0";
};
template <>
struct Traits<GaussianNbClassifier> {
  static ModelSpec Spec() { return GaussianNbParams{}; }
  static constexpr std::string_view kKind = "gaussian_nb";
  static constexpr bool kHasImportances = false;
  static void Tamper(nlohmann::json& j) { j["var"][3] = -1.0; }
  static constexpr const char* kTamperedField = "var[3]";
};
template <>
struct Traits<KnnClassifier> {
  static ModelSpec Spec() { return KnnParams{.k = 5}; }
  static constexpr std::string_view kKind = "knn";
  static constexpr bool kHasImportances = false;
  static void Tamper(nlohmann::json& j) { j["labels"][5] = 99; }
  static constexpr const char* kTamperedField = "labels[5] = 99";
};
template <>
struct Traits<SvmClassifier> {
  static ModelSpec Spec() { return SvmParams{.C = 2.0, .seed = 3}; }
  static constexpr std::string_view kKind = "svm";
  static constexpr bool kHasImportances = false;
  static void Tamper(nlohmann::json& j) { j["label"][1] = 7; }
  static constexpr const char* kTamperedField = "label[1] = 7";
};
template <>
struct Traits<MlpClassifier> {
  static ModelSpec Spec() { return MlpParams{.hidden = {16, 16}, .epochs = 60, .seed = 5}; }
  static constexpr std::string_view kKind = "mlp";
  static constexpr bool kHasImportances = false;
  static void Tamper(nlohmann::json& j) { j["classes"][1] = 7; }
  static constexpr const char* kTamperedField = "classes[1] = 7";
};
template <>
struct Traits<LogisticRegressionClassifier> {
  static ModelSpec Spec() { return LogisticRegressionParams{.C = 0.5}; }
  static constexpr std::string_view kKind = "logistic_regression";
  static constexpr bool kHasImportances = false;
  static void Tamper(nlohmann::json& j) { j["coef"][2] = "x"; }
  static constexpr const char* kTamperedField = "coef[2] must be a number";
};
template <>
struct Traits<DecisionTreeClassifier> {
  static ModelSpec Spec() { return DecisionTreeParams{.max_depth = 8, .seed = 4}; }
  static constexpr std::string_view kKind = "decision_tree";
  static constexpr bool kHasImportances = true;
  static void Tamper(nlohmann::json& j) { j["left"][0] = 0; }
  static constexpr const char* kTamperedField = "left[0] = 0";
};
template <>
struct Traits<XgboostClassifier> {
  static ModelSpec Spec() { return XgboostParams{.num_rounds = 15, .max_depth = 4, .seed = 3}; }
  static constexpr std::string_view kKind = "xgboost";
  static constexpr bool kHasImportances = false;
  // Valid base64, but not a booster.
  static void Tamper(nlohmann::json& j) { j["booster"] = "e30AAAAAAAAA"; }
  static constexpr const char* kTamperedField = "field 'booster' is not a valid xgboost model";
};

template <>
struct Traits<KnnVoteClassifier> {
  // The columns in three groups of consecutive columns (the contract's problem has dim 5).
  static ModelSpec SpecForDim(std::size_t dim) {
    KnnVoteParams p{.k = 3, .vote_by = "given", .groups = {}, .seed = 2};
    for (std::size_t j = 0; j < dim; ++j) p.groups.push_back(j * 3 / dim);
    return p;
  }
  static ModelSpec Spec() { return SpecForDim(5); }
  static constexpr std::string_view kKind = "knn_vote";
  static constexpr bool kHasImportances = false;
  static void Tamper(nlohmann::json& j) { j["params"]["groups"] = {0, 2, 2, 2, 2}; }
  static constexpr const char* kTamperedField = "group 1 holds no column";
};

// The spec of C for rows of `dim` features (a kNN vote's groups name the columns).
template <class C>
ModelSpec SpecForDim(std::size_t dim) {
  if constexpr (requires { Traits<C>::SpecForDim(dim); }) {
    return Traits<C>::SpecForDim(dim);
  } else {
    return Traits<C>::Spec();
  }
}

template <class C>
class ClassifierContract : public ::testing::Test {
 protected:
  ClassifierContract() : problem_(MakeProblem(240, 5, 4, 4, 2024)) {}

  std::unique_ptr<Classifier> Fitted() const {
    auto c = MakeClassifier(Traits<C>::Spec());
    c->Fit(problem_.x, problem_.rows, problem_.dim, problem_.y, problem_.num_classes);
    return c;
  }

  std::filesystem::path TempPath() const {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    std::string name = std::string("underfoot_contract_") + info->test_suite_name() + "_" + info->name() + ".model";
    std::replace(name.begin(), name.end(), '/', '_');
    return std::filesystem::temp_directory_path() / name;
  }

  // Queries: the training rows and fresh rows of the same problem.
  std::vector<std::vector<double>> Queries() const {
    std::vector<std::vector<double>> q;
    for (std::size_t r = 0; r < problem_.rows; ++r) {
      q.emplace_back(problem_.x.begin() + static_cast<std::ptrdiff_t>(r * problem_.dim),
                     problem_.x.begin() + static_cast<std::ptrdiff_t>((r + 1) * problem_.dim));
    }
    const Problem fresh = MakeProblem(100, problem_.dim, 4, 4, 99);
    for (std::size_t r = 0; r < fresh.rows; ++r) {
      q.emplace_back(fresh.x.begin() + static_cast<std::ptrdiff_t>(r * fresh.dim),
                     fresh.x.begin() + static_cast<std::ptrdiff_t>((r + 1) * fresh.dim));
    }
    return q;
  }

  std::string LoadError(const std::filesystem::path& path) const {
    try {
      io::LoadClassifier(path);
    } catch (const io::ModelFileError& e) {
      return e.what();
    }
    return "";
  }

  Problem problem_;
};

using AllClassifiers =
    ::testing::Types<RandomForestClassifier, GaussianNbClassifier, KnnClassifier, SvmClassifier, MlpClassifier,
                     LogisticRegressionClassifier, DecisionTreeClassifier, XgboostClassifier, KnnVoteClassifier>;
TYPED_TEST_SUITE(ClassifierContract, AllClassifiers);

TYPED_TEST(ClassifierContract, FitsAndPredictsConsistently) {
  const auto c = this->Fitted();
  EXPECT_EQ(c->Kind(), Traits<TypeParam>::kKind);
  EXPECT_NE(dynamic_cast<const TypeParam*>(c.get()), nullptr);
  EXPECT_EQ(c->Dim(), 5U);
  EXPECT_EQ(c->NumClasses(), 4U);
  EXPECT_EQ(c->Spec(), Traits<TypeParam>::Spec());
  std::size_t correct = 0;
  for (std::size_t r = 0; r < this->problem_.rows; ++r) {
    const std::span<const double> x(this->problem_.x.data() + r * 5, 5);
    std::vector<double> p(4);
    const std::int32_t label = c->PredictProba(x, p);
    EXPECT_EQ(label, c->Predict(x));
    double sum = 0;
    for (const double v : p) {
      EXPECT_GE(v, 0.0);
      sum += v;
    }
    EXPECT_NEAR(sum, 1.0, 1e-12);
    correct += label == this->problem_.y[r] ? 1 : 0;
  }
  EXPECT_GT(static_cast<double>(correct) / static_cast<double>(this->problem_.rows), 0.7);
  const auto importances = c->FeatureImportances();
  if (Traits<TypeParam>::kHasImportances) {
    ASSERT_EQ(importances.size(), 5U);
    double sum = 0;
    for (const double v : importances) sum += v;
    EXPECT_NEAR(sum, 1.0, 1e-12);
  } else {
    EXPECT_TRUE(importances.empty());
  }
}

TYPED_TEST(ClassifierContract, SaveLoadGivesBitIdenticalOutputs) {
  const auto c = this->Fitted();
  const auto path = this->TempPath();
  io::SaveClassifier(path, *c);
  const auto loaded = io::LoadClassifier(path);
  std::filesystem::remove(path);
  ASSERT_NE(loaded, nullptr);
  EXPECT_EQ(loaded->Kind(), c->Kind());
  EXPECT_EQ(loaded->Dim(), c->Dim());
  EXPECT_EQ(loaded->NumClasses(), c->NumClasses());
  EXPECT_EQ(loaded->Spec(), c->Spec());
  EXPECT_EQ(loaded->ToJson(), c->ToJson());
  EXPECT_EQ(loaded->FeatureImportances(), c->FeatureImportances());
  for (const auto& q : this->Queries()) {
    std::vector<double> a(4), b(4);
    EXPECT_EQ(c->PredictProba(q, a), loaded->PredictProba(q, b));
    EXPECT_EQ(std::memcmp(a.data(), b.data(), a.size() * sizeof(double)), 0);
    EXPECT_EQ(c->Predict(q), loaded->Predict(q));
  }
}

TYPED_TEST(ClassifierContract, DamagedTruncatedAndTamperedFilesAreRefused) {
  const auto c = this->Fitted();
  const auto path = this->TempPath();
  io::SaveClassifier(path, *c);
  std::string image;
  {
    std::ifstream in(path, std::ios::binary);
    std::ostringstream s;
    s << in.rdbuf();
    image = s.str();
  }
  const auto write = [&](const std::string& text) {
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out << text;
  };
  // One changed byte in the payload: the checksum no longer matches.
  std::string damaged = image;
  const std::size_t pos = damaged.find("num_classes");
  ASSERT_NE(pos, std::string::npos);
  damaged[pos] = 'N';
  write(damaged);
  EXPECT_NE(this->LoadError(path).find("checksum mismatch"), std::string::npos) << this->LoadError(path);
  // Truncated.
  write(image.substr(0, image.size() / 2));
  EXPECT_NE(this->LoadError(path).find("truncated"), std::string::npos) << this->LoadError(path);
  // Tampered with a valid checksum (re-enveloped): the payload check names the field.
  nlohmann::json payload = c->ToJson();
  Traits<TypeParam>::Tamper(payload);
  io::WriteModelFile(path, "classifier", payload);
  const std::string err = this->LoadError(path);
  EXPECT_NE(err.find(Traits<TypeParam>::kTamperedField), std::string::npos) << err;
  EXPECT_NE(err.find(path.string()), std::string::npos) << err;
  // A missing field.
  payload = c->ToJson();
  payload.erase("dim");
  io::WriteModelFile(path, "classifier", payload);
  EXPECT_NE(this->LoadError(path).find("field 'dim' is missing"), std::string::npos) << this->LoadError(path);
  // Another model kind.
  io::WriteModelFile(path, "foot_force", c->ToJson());
  EXPECT_NE(this->LoadError(path).find("expected a 'classifier' model"), std::string::npos);
  std::filesystem::remove(path);
}

TYPED_TEST(ClassifierContract, FitRefusesBadInputNamingRowAndColumn) {
  auto c = MakeClassifier(Traits<TypeParam>::Spec());
  Problem p = this->problem_;
  p.x[2 * p.dim + 1] = std::numeric_limits<double>::infinity();
  try {
    c->Fit(p.x, p.rows, p.dim, p.y, p.num_classes);
    ADD_FAILURE() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("row 2, column 1"), std::string::npos) << e.what();
  }
  p = this->problem_;
  p.y[4] = 4;
  try {
    c->Fit(p.x, p.rows, p.dim, p.y, p.num_classes);
    ADD_FAILURE() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("y[row 4] = 4"), std::string::npos) << e.what();
  }
  EXPECT_THROW(c->Fit(p.x, p.rows - 1, p.dim, p.y, p.num_classes), std::invalid_argument);  // sizes
  // Not fitted: no prediction, no file.
  std::vector<double> out(4);
  EXPECT_THROW(c->PredictProba(std::vector<double>(5, 0.0), out), std::logic_error);
  EXPECT_THROW(io::SaveClassifier(this->TempPath(), *c), std::logic_error);
  const auto fitted = this->Fitted();
  EXPECT_THROW(fitted->PredictProba(std::vector<double>(4, 0.0), out), std::invalid_argument);
}

TYPED_TEST(ClassifierContract, ClassWithoutRowsIsNeverPredicted) {
  const Problem p = MakeProblem(200, 3, 3, 4, 5);  // classes 0..2 have rows, class 3 none
  auto c = MakeClassifier(SpecForDim<TypeParam>(p.dim));
  c->Fit(p.x, p.rows, p.dim, p.y, p.num_classes);
  EXPECT_EQ(c->NumClasses(), 4U);
  for (std::size_t r = 0; r < p.rows; ++r) {
    std::vector<double> out(4);
    EXPECT_NE(c->PredictProba(std::span<const double>(p.x.data() + r * 3, 3), out), 3);
    EXPECT_EQ(out[3], 0.0);
  }
}

TYPED_TEST(ClassifierContract, FittingIsDeterministicAndReportsProgress) {
  auto a = MakeClassifier(Traits<TypeParam>::Spec());
  std::size_t calls = 0, last_done = 0, last_total = 0;
  a->SetFitProgress([&](std::size_t done, std::size_t total) {
    ++calls;
    last_done = done;
    last_total = total;
  });
  a->Fit(this->problem_.x, this->problem_.rows, this->problem_.dim, this->problem_.y, this->problem_.num_classes);
  EXPECT_GE(calls, 1U);
  EXPECT_EQ(last_done, last_total);
  EXPECT_EQ(a->ToJson(), this->Fitted()->ToJson());
}

// The forest predicts on the fast layout (models/fast_forest.hpp): its labels and probabilities are
// ForestPredictProba's on the forest itself, bit for bit, fitted and loaded, on the training rows,
// fresh rows and every threshold (at it and one double above); a forest whose thresholds are not
// float32 values (a hand-edited file) runs the plain walk.
TEST(ClassifierContractForest, FastLayoutGivesForestPredictProbaBitForBit) {
  const Problem p = MakeProblem(300, 5, 4, 4, 21);
  const Problem fresh = MakeProblem(200, 5, 4, 4, 22);
  RandomForestClassifier rf(RandomForestParams{.num_trees = 40, .seed = 9});
  rf.Fit(p.x, p.rows, p.dim, p.y, p.num_classes);
  ASSERT_TRUE(rf.UsesFastForest());
  const auto loaded = ClassifierFromJson(rf.ToJson());
  const auto* loaded_rf = dynamic_cast<const RandomForestClassifier*>(loaded.get());
  ASSERT_NE(loaded_rf, nullptr);
  EXPECT_TRUE(loaded_rf->UsesFastForest());
  std::vector<double> queries = p.x;
  queries.insert(queries.end(), fresh.x.begin(), fresh.x.end());
  for (const ForestNode& n : rf.model().nodes) {
    if (n.IsLeaf()) continue;
    for (const double v : {n.threshold, std::nextafter(n.threshold, 1e300)}) {
      for (std::size_t j = 0; j < p.dim; ++j) queries.push_back(j == static_cast<std::size_t>(n.feature) ? v : 0.5);
    }
  }
  const std::size_t rows = queries.size() / p.dim;
  std::size_t right_of_threshold = 0;
  for (std::size_t r = 0; r < rows; ++r) {
    const std::span<const double> x(queries.data() + r * p.dim, p.dim);
    std::vector<double> want(4), got(4), got_loaded(4);
    const std::int32_t label = ForestPredictProba(rf.model().View(), x, want);
    EXPECT_EQ(rf.PredictProba(x, got), label) << "row " << r;
    EXPECT_EQ(loaded->PredictProba(x, got_loaded), label) << "row " << r;
    EXPECT_EQ(std::memcmp(want.data(), got.data(), 4 * sizeof(double)), 0) << "row " << r;
    EXPECT_EQ(std::memcmp(want.data(), got_loaded.data(), 4 * sizeof(double)), 0) << "row " << r;
    right_of_threshold += r >= p.rows + fresh.rows && (r - p.rows - fresh.rows) % 2 == 1 ? 1 : 0;
  }
  EXPECT_GT(right_of_threshold, 0U);
  // A threshold that is not a float32 value: loaded, it predicts with the plain walk.
  nlohmann::json j = rf.ToJson();
  std::size_t internal = 0;
  while (j["feature"][internal].get<std::int64_t>() < 0) ++internal;
  j["threshold"][internal] = j["threshold"][internal].get<double>() + 1e-12;
  const auto edited = ClassifierFromJson(j);
  const auto* edited_rf = dynamic_cast<const RandomForestClassifier*>(edited.get());
  ASSERT_NE(edited_rf, nullptr);
  EXPECT_FALSE(edited_rf->UsesFastForest());
  std::vector<double> a(4), b(4);
  const std::span<const double> x0(p.x.data(), p.dim);
  EXPECT_EQ(edited->PredictProba(x0, a), ForestPredictProba(edited_rf->model().View(), x0, b));
  EXPECT_EQ(a, b);
}

// kNN queries skip the rows proven too far (models/knn_filter.hpp): the labels and probabilities are
// KnnPredictProba's on the stored rows, bit for bit, fitted and loaded, standardised or not, on the
// training rows (a query at distance 0 from its row), fresh rows and a query far outside.
TEST(ClassifierContractKnn, FilterGivesKnnPredictProbaBitForBit) {
  const Problem p = MakeProblem(400, 5, 4, 4, 31);
  const Problem fresh = MakeProblem(150, 5, 4, 4, 32);
  for (const bool standardize : {false, true}) {
    KnnClassifier knn(KnnParams{.k = 5, .standardize = standardize});
    knn.Fit(p.x, p.rows, p.dim, p.y, p.num_classes);
    ASSERT_TRUE(knn.UsesFilter());
    const auto loaded = ClassifierFromJson(knn.ToJson());
    std::vector<double> queries = p.x;
    queries.insert(queries.end(), fresh.x.begin(), fresh.x.end());
    for (std::size_t j = 0; j < p.dim; ++j) queries.push_back(1e6 * static_cast<double>(j + 1));
    for (std::size_t r = 0; r < queries.size() / p.dim; ++r) {
      const std::span<const double> x(queries.data() + r * p.dim, p.dim);
      std::vector<double> z(x.begin(), x.end());
      if (standardize)
        for (std::size_t j = 0; j < p.dim; ++j) z[j] = (x[j] - knn.mean()[j]) / knn.scale()[j];
      std::vector<double> want(4), got(4), got_loaded(4);
      const std::int32_t label = KnnPredictProba(knn.set().View(), 5, std::span<const double>(z), want);
      EXPECT_EQ(knn.PredictProba(x, got), label) << "row " << r;
      EXPECT_EQ(loaded->PredictProba(x, got_loaded), label) << "row " << r;
      EXPECT_EQ(want, got) << "row " << r;
      EXPECT_EQ(want, got_loaded) << "row " << r;
    }
  }
}

// Forest-specific tampering: every index the loader must check.
TEST(ClassifierLoad, ForestIndicesAreChecked) {
  const Problem p = MakeProblem(120, 3, 3, 3, 8);
  RandomForestClassifier rf(RandomForestParams{.num_trees = 3});
  rf.Fit(p.x, p.rows, p.dim, p.y, p.num_classes);
  const nlohmann::json good = rf.ToJson();
  ASSERT_NO_THROW(ClassifierFromJson(good));
  const auto error_of = [](const nlohmann::json& j) -> std::string {
    try {
      ClassifierFromJson(j);
    } catch (const std::invalid_argument& e) {
      return e.what();
    }
    return "";
  };
  const auto second_root = good["tree_roots"][1].get<std::int64_t>();
  nlohmann::json j = good;
  j["right"][0] = second_root;  // into the next tree
  EXPECT_NE(error_of(j).find("right[0]"), std::string::npos) << error_of(j);
  j = good;
  j["left"][0] = 1000000;
  EXPECT_NE(error_of(j).find("left[0] = 1000000"), std::string::npos) << error_of(j);
  j = good;
  j["feature"][0] = 3;
  EXPECT_NE(error_of(j).find("feature[0] = 3"), std::string::npos) << error_of(j);
  j = good;
  j["value"][1] = 3;
  EXPECT_NE(error_of(j).find("value[1] = 3"), std::string::npos) << error_of(j);
  j = good;
  j["tree_roots"][1] = 0;
  EXPECT_NE(error_of(j).find("tree_roots"), std::string::npos) << error_of(j);
  j = good;
  j["threshold"].erase(0);
  EXPECT_NE(error_of(j).find("'threshold' has"), std::string::npos) << error_of(j);
  j = good;
  j["type"] = "boosting";
  EXPECT_NE(error_of(j).find("boosting"), std::string::npos) << error_of(j);
}

}  // namespace
}  // namespace underfoot::models::train
