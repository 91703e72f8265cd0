// An RBF SVM for the microcontroller check (issue 7, scripts/mcu_check.sh, docs/mcu.md): the
// skin-vibration texture SVM (issue 6) on the quick simulated protocol, fitted with Platt
// probabilities on a 70 % stratified split of the sliding records with the descriptor set
// activity+mobility+complexity, saved as a classifier model file; the held-out records' descriptors
// are written as a CSV for `underfoot export --input`.
//
//   underfoot_mcu_svm_reference <out dir>   -> <out dir>/svm.model, <out dir>/svm_rows.csv
#include <fmt/format.h>

#include <cstdio>
#include <exception>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "underfoot/features/skin_descriptors.hpp"
#include "underfoot/io/classifier_file.hpp"
#include "underfoot/models/train/classifier.hpp"
#include "underfoot/pipelines/skin_vibration.hpp"
#include "underfoot/pipelines/skin_vibration_common.hpp"

namespace {

namespace fs = std::filesystem;
namespace pl = underfoot::pipelines;
namespace mt = underfoot::models::train;

int Run(const fs::path& out) {
  const auto options = pl::SkinVibrationProtocol(true);
  const auto data = pl::BuildSkinDataset(options);
  const auto& set = pl::skin::FindSet("activity+mobility+complexity");
  const auto split = pl::skin::StratifiedSplit(data.sliding_texture, 0.7, options.seed);
  const std::size_t dim = underfoot::features::SkinSelectionLength(set.parts, 2);
  const auto x_train = pl::skin::SelectRows(data.sliding, split.train, 2, set.parts);
  const auto y_train = pl::skin::GatherLabels(data.sliding_texture, split.train);
  std::int32_t classes = 0;
  for (const auto y : data.sliding_texture) classes = std::max(classes, y + 1);
  mt::SvmClassifier svm(mt::SvmParams{.C = 10.0, .gamma = 0.0, .probability = true});
  svm.Fit(x_train, split.train.size(), dim, y_train, static_cast<std::size_t>(classes));
  fs::create_directories(out);
  underfoot::io::SaveClassifier(out / "svm.model", svm);
  const auto x_test = pl::skin::SelectRows(data.sliding, split.test, 2, set.parts);
  std::ofstream csv(out / "svm_rows.csv");
  for (std::size_t j = 0; j < dim; ++j) csv << (j ? "," : "") << "f" << j;
  csv << "\n";
  for (std::size_t r = 0; r < split.test.size(); ++r) {
    for (std::size_t j = 0; j < dim; ++j) csv << (j ? "," : "") << fmt::format("{}", x_test[r * dim + j]);
    csv << "\n";
  }
  if (!csv) throw std::runtime_error((out / "svm_rows.csv").string() + ": cannot write");
  std::printf(
      "svm: %d textures, %zu descriptors (activity+mobility+complexity), %zu support vectors, trained on %zu records, "
      "%zu test rows\n",
      classes, dim, svm.model().NumSupportVectors(), split.train.size(), split.test.size());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s <out dir>\n", argv[0]);
    return 2;
  }
  try {
    return Run(argv[1]);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "mcu_svm_reference: %s\n", e.what());
    return 1;
  }
}
