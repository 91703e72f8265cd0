// Writes one small fitted classifier of every type as a "classifier" model file, the seeds of
// fuzz_model_file for that kind (no CLI command saves a bare classifier). Not run by
// scripts/fuzz.sh; fuzz/make_seeds.py turns the files into seeds (docs/fuzzing.md):
//   build/fuzz/fuzz/fuzz_make_classifier_seeds <out_dir>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "underfoot/core/random.hpp"
#include "underfoot/io/classifier_file.hpp"
#include "underfoot/models/train/classifier.hpp"

using namespace underfoot::models::train;

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s OUT_DIR\n", argv[0]);
    return 2;
  }
  const std::filesystem::path out = argv[1];
  std::filesystem::create_directories(out);
  // Three classes in three dimensions, 12 rows each, around distinct centres.
  constexpr std::size_t kDim = 3, kClasses = 3, kPerClass = 12;
  underfoot::core::SplitMix64 rng(7);
  std::vector<double> x;
  std::vector<std::int32_t> y;
  for (std::size_t c = 0; c < kClasses; ++c) {
    for (std::size_t i = 0; i < kPerClass; ++i) {
      for (std::size_t d = 0; d < kDim; ++d) x.push_back((d == c ? 2.0 : 0.0) + rng.Uniform() - 0.5);
      y.push_back(static_cast<std::int32_t>(c));
    }
  }
  const std::size_t rows = y.size();
  const std::vector<std::pair<std::string, ModelSpec>> specs = {
      {"random_forest", RandomForestParams{.num_trees = 2, .max_depth = 3, .threads = 1}},
      {"gaussian_nb", GaussianNbParams{}},
      {"knn", KnnParams{.k = 3}},
      {"svm", SvmParams{}},
      {"mlp", MlpParams{.hidden = {4}, .epochs = 5}},
      {"logistic_regression", LogisticRegressionParams{.max_iter = 50}},
      {"decision_tree", DecisionTreeParams{.max_depth = 3}},
      {"xgboost", XgboostParams{.num_rounds = 2, .max_depth = 2}},
      {"knn_vote", KnnVoteParams{.k = 3, .vote_by = "given", .groups = {0, 1, 0}}},
  };
  try {
    for (const auto& [name, spec] : specs) {
      auto c = MakeClassifier(spec);
      c->Fit(x, rows, kDim, y, kClasses);
      const auto path = out / ("classifier_" + name + ".model");
      underfoot::io::SaveClassifier(path, *c);
      std::printf("wrote %s (%ju bytes)\n", path.string().c_str(),
                  static_cast<std::uintmax_t>(std::filesystem::file_size(path)));
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "make_classifier_seeds: %s\n", e.what());
    return 1;
  }
  return 0;
}
