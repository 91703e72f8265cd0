#pragma once
// The forests of forest_code_test: trained ones of every shape and a hand-built one with the thresholds
// the bit comparisons must get right (-0.0, 0.0, negative, +-infinity, the largest and smallest
// floats). tests/models/forest_code_gen.cpp writes their code (train::ForestCode) at build time, and
// the test trains them again (training is deterministic) to compare the code with ForestPredictProba.
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "underfoot/core/random.hpp"
#include "underfoot/models/train/random_forest_train.hpp"

namespace underfoot::models::forest_code_fixture {

struct Problem {
  std::vector<double> x;
  std::vector<std::int32_t> y;
  std::size_t rows = 0, dim = 0;
};

inline Problem MakeProblem(std::size_t rows, std::size_t dim, std::size_t classes, std::uint64_t seed) {
  core::SplitMix64 rng(seed);
  Problem p{{}, {}, rows, dim};
  for (std::size_t r = 0; r < rows; ++r) {
    const auto c = static_cast<std::int32_t>(rng.UniformIndex(classes));
    p.y.push_back(c);
    for (std::size_t j = 0; j < dim; ++j)  // negative and positive features, some around 0
      p.x.push_back(j % 3 == 0   ? static_cast<double>(c) * 0.7 + rng.Uniform()
                    : j % 3 == 1 ? rng.Uniform() * 10.0 - 5.0
                                 : (rng.Uniform() - 0.5) * 1e-3 * static_cast<double>(c + 1));
  }
  return p;
}

struct Case {
  std::string name;  // the namespace of its code
  train::RandomForestModel model;
};

inline std::vector<Case> Cases() {
  std::vector<Case> out;
  const Problem p = MakeProblem(300, 7, 9, 21);  // 9 classes: three 64-bit vote locals
  const train::RandomForestParams shapes[] = {
      {.num_trees = 20, .seed = 3},
      {.num_trees = 7, .max_depth = 3, .seed = 4},
      {.num_trees = 9, .min_samples_leaf = 20, .seed = 5},
      {.num_trees = 5, .max_depth = 1, .seed = 6, .max_bins = 0},
  };
  int i = 0;
  for (const auto& params : shapes)
    out.push_back(
        {"uf_code_trained" + std::to_string(i++), train::TrainRandomForest(p.x, p.rows, p.dim, p.y, 9, params)});
  // One class only: one-leaf trees.
  Problem one = p;
  for (auto& y : one.y) y = 2;
  out.push_back({"uf_code_one_leaf", train::TrainRandomForest(one.x, one.rows, one.dim, one.y, 9, {.num_trees = 3})});
  // Hand-built: a chain of every special threshold on feature 0 (left: a leaf of the node's class),
  // then a tree on feature 1, and a leaf tree.
  train::RandomForestModel h;
  h.dim = 2;
  h.num_classes = 5;
  const double inf = std::numeric_limits<double>::infinity();
  const double fmax = std::numeric_limits<float>::max(), fmin = std::numeric_limits<float>::denorm_min();
  const double thresholds[] = {-0.0, 0.0, -1.5, 2.5, inf, -inf, fmax, -fmax, fmin, -fmin};
  for (const double t : thresholds) {
    const auto at = static_cast<std::int32_t>(h.nodes.size());
    h.tree_roots.push_back(static_cast<std::uint32_t>(at));
    h.nodes.push_back({t, 0, at + 1, at + 2, 0});
    h.nodes.push_back({0, kForestLeaf, -1, -1, static_cast<std::int32_t>(h.tree_roots.size() % 5)});
    h.nodes.push_back({0, kForestLeaf, -1, -1, static_cast<std::int32_t>((h.tree_roots.size() + 2) % 5)});
  }
  const auto at = static_cast<std::int32_t>(h.nodes.size());
  h.tree_roots.push_back(static_cast<std::uint32_t>(at));
  h.nodes.push_back({-0.25, 1, at + 1, at + 4, 0});
  h.nodes.push_back({-3.0, 1, at + 2, at + 3, 0});
  h.nodes.push_back({0, kForestLeaf, -1, -1, 4});
  h.nodes.push_back({0, kForestLeaf, -1, -1, 3});
  h.nodes.push_back({0, kForestLeaf, -1, -1, 1});
  h.tree_roots.push_back(static_cast<std::uint32_t>(h.nodes.size()));
  h.nodes.push_back({0, kForestLeaf, -1, -1, 4});
  out.push_back({"uf_code_hand_built", std::move(h)});
  return out;
}

}  // namespace underfoot::models::forest_code_fixture
