// The forest of emlearn's published size figure (10 trees of depth 10 on 60 features; emlearn
// reports 4.6 KB float / 2.2 KB int16 on a Cortex-M4F), trained here on the simulated impact pad's
// first 60 features, exported in our compact layout (float and int16) with 200 test rows and the
// host's votes on them, for the firmware size table (scripts/mcu_check.sh, docs/mcu.md).
//
//   underfoot_mcu_forest_reference <out dir> <cortex-m4|cortex-m0plus>
//     -> <out dir>/forest10{,_int16}/{model.h,input.h,host.txt}
#include <fmt/format.h>

#include <cstdio>
#include <exception>
#include <filesystem>
#include <string>
#include <vector>

#include "underfoot/eval/svg.hpp"
#include "underfoot/models/random_forest.hpp"
#include "underfoot/models/train/compact_forest_build.hpp"
#include "underfoot/pipelines/impact_pad.hpp"
#include "underfoot/pipelines/mcu_export.hpp"

namespace {

namespace fs = std::filesystem;
namespace pl = underfoot::pipelines;
namespace mt = underfoot::models::train;

constexpr std::size_t kFeatures = 60, kTestRows = 200;

int Run(const fs::path& out, pl::McuTarget target) {
  pl::ImpactPadDatasetOptions opts;
  opts.trials = 2;
  opts.corrupted_variants = false;
  const auto data = pl::BuildImpactPadDataset(opts);
  const std::size_t rows = data.rows();
  if (rows <= kTestRows) throw std::runtime_error("too few simulated impacts");
  // Train on all but the last kTestRows impacts, on the first 60 features.
  std::vector<double> x;
  std::vector<std::int32_t> y;
  for (std::size_t r = 0; r + kTestRows < rows; ++r) {
    const auto row = data.Row(r);
    x.insert(x.end(), row.begin(), row.begin() + kFeatures);
    y.push_back(data.y[r]);
  }
  const auto forest = mt::TrainRandomForest(x, y.size(), kFeatures, y, data.classes.size(),
                                            mt::RandomForestParams{.num_trees = 10, .max_depth = 10, .threads = 2});
  const auto compact = mt::BuildCompactForest(forest);
  std::vector<std::vector<float>> test;
  for (std::size_t r = rows - kTestRows; r < rows; ++r) {
    const auto row = data.Row(r);
    test.emplace_back(row.begin(), row.begin() + kFeatures);
  }
  for (const bool fixed : {false, true}) {
    const fs::path dir = out / (fixed ? "forest10_int16" : "forest10");
    fs::create_directories(dir);
    underfoot::eval::WriteTextFile(
        dir / "model.h",
        pl::CompactForestHeader(compact, data.classes, fixed, "forest10 (simulated impact pad, 60 features)", target));
    underfoot::eval::WriteTextFile(dir / "input.h",
                                   pl::FeatureRowsHeader(test, "forest", "the last 200 simulated impacts"));
    // The host's votes: the trained forest on the same float rows (identical to the compact float
    // forest, a test); the int16 image is compared with its own host build and this file's labels.
    std::string lines;
    std::vector<double> proba(data.classes.size());
    const auto f32 = forest.NodesF32();
    const underfoot::models::ForestViewF32 view{f32, forest.tree_roots, kFeatures, data.classes.size()};
    for (std::size_t i = 0; i < test.size(); ++i) {
      const auto label = underfoot::models::ForestPredictProba(view, test[i], proba);
      lines += fmt::format("row {} label {} p", i + 1, label);
      for (const double p : proba) lines += fmt::format(" {}", pl::McuFloatBits(p));
      lines += "\n";
    }
    lines += fmt::format("done {}\n", test.size());
    underfoot::eval::WriteTextFile(dir / "host.txt", lines);
  }
  std::printf(
      "forest10: %zu trees, %zu internal nodes (%zu nodes trained, %zu leaves), %zu features, trained on %zu impacts\n",
      compact.tree_offset.size(), compact.nodes_f32.size(), compact.source_nodes, compact.source_leaves, kFeatures,
      y.size());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: %s <out dir> <cortex-m4|cortex-m0plus>\n", argv[0]);
    return 2;
  }
  try {
    return Run(argv[1], pl::McuTargetFromName(argv[2]));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "mcu_forest_reference: %s\n", e.what());
    return 1;
  }
}
