// train::MlpNetwork / TrainMlp / MlpClassifier: the forward pass, loss, gradient and one Adam step of
// a hand-sized net against numpy (tools/make_detector_fixture.py) and against the hand values in
// the comments; finite-difference gradients with and without dropout; XOR; accuracy next to
// scikit-learn's MLPClassifier; determinism; parameter errors naming the field.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <stdexcept>
#include <string>
#include <vector>

#include "detector_fixture.hpp"
#include "underfoot/core/random.hpp"
#include "underfoot/models/train/classifier.hpp"

namespace underfoot::models::train {
namespace {

using detector_testing::Fixture;

std::vector<double> Flat(const nlohmann::json& rows) {
  std::vector<double> out;
  for (const auto& r : rows) {
    if (r.is_array()) {
      for (const auto& v : r) out.push_back(v.get<double>());
    } else {
      out.push_back(r.get<double>());
    }
  }
  return out;
}

void ExpectNear(const std::vector<double>& got, const std::vector<double>& want, double tol, const std::string& what) {
  ASSERT_EQ(got.size(), want.size()) << what;
  for (std::size_t i = 0; i < got.size(); ++i) EXPECT_NEAR(got[i], want[i], tol) << what << "[" << i << "]";
}

// The 2-2-2 net of the fixture (W0 = [[0.5, -0.3], [0.2, 0.8]], b0 = [0.1, -0.2],
// W1 = [[1, -1], [-0.5, 0.7]], b1 = [0.05, -0.05]), batch X = [[1, 2], [-1, 0.5], [0.3, -0.7]], y = [0, 1, 1].
// By hand, row 0: z0 = [0.5 + 0.4 + 0.1, -0.3 + 1.6 - 0.2] = [1.0, 1.1] = h (both > 0);
// z1 = [1.0 - 0.55 + 0.05, -1.0 + 0.77 - 0.05] = [0.5, -0.28]; p = softmax = [1 / (1 + e^-0.78), ...]
// = [0.6856801, 0.3143199]. Row 1: z0 = [-0.3, 0.5], h = [0, 0.5], z1 = [-0.2, 0.3]. Row 2: z0 = [0.11, -0.85],
// h = [0.11, 0], z1 = [0.16, -0.16]. Adam's first step from zero moments is m^ = g, v^ = g^2, so each
// parameter moves by -lr g / (|g| + eps), i.e. by -1e-3 sign(g) up to eps.
TEST(MlpNetwork, ForwardLossGradientAndAdamStepMatchNumpy) {
  const auto& h = Fixture().at("mlp_hand");
  MlpNetwork net = MlpNetwork::Zeros({2, 2, 2});
  net.weights[0] = Flat(h.at("W0"));
  net.biases[0] = Flat(h.at("b0"));
  net.weights[1] = Flat(h.at("W1"));
  net.biases[1] = Flat(h.at("b1"));
  const std::vector<double> x = Flat(h.at("X"));
  const auto y = h.at("y").get<std::vector<std::int32_t>>();
  const double alpha = h.at("alpha").get<double>();

  const MlpForwardCache cache = MlpForward(net, x, 3);
  ExpectNear(cache.activations[1], Flat(h.at("hidden")), 1e-15, "hidden");
  ExpectNear(cache.activations[2], Flat(h.at("proba")), 1e-15, "proba");
  EXPECT_NEAR(cache.activations[2][0], 0.6856801, 1e-7);  // the hand value above
  EXPECT_EQ(cache.activations[1][2], 0.0);                // row 1, unit 0: ReLU(-0.3)
  EXPECT_NEAR(MlpLoss(net, cache, y, alpha), h.at("loss").get<double>(), 1e-15);

  const MlpGradients g = MlpBackward(net, cache, y, alpha);
  ExpectNear(g.weights[0], Flat(h.at("grad_W0")), 1e-15, "grad_W0");
  ExpectNear(g.biases[0], Flat(h.at("grad_b0")), 1e-15, "grad_b0");
  ExpectNear(g.weights[1], Flat(h.at("grad_W1")), 1e-15, "grad_W1");
  ExpectNear(g.biases[1], Flat(h.at("grad_b1")), 1e-15, "grad_b1");

  AdamState adam;
  const MlpNetwork before = net;
  MlpAdamStep(net, g, adam, MlpParams{});
  EXPECT_EQ(adam.t, 1U);
  ExpectNear(net.weights[0], Flat(h.at("adam_W0")), 1e-15, "adam_W0");
  ExpectNear(net.biases[0], Flat(h.at("adam_b0")), 1e-15, "adam_b0");
  ExpectNear(net.weights[1], Flat(h.at("adam_W1")), 1e-15, "adam_W1");
  ExpectNear(net.biases[1], Flat(h.at("adam_b1")), 1e-15, "adam_b1");
  for (std::size_t i = 0; i < 4; ++i) {  // the hand rule: a step of -1e-3 sign(g)
    const double gi = g.weights[1][i];
    EXPECT_NEAR(net.weights[1][i] - before.weights[1][i], -1e-3 * (gi > 0 ? 1.0 : -1.0), 1e-8) << i;
  }
}

// Central differences of MlpLoss against MlpBackward on a 3-5-4-3 net; with dropout the rng is
// copied so that every evaluation draws the same masks.
void CheckGradient(double dropout) {
  MlpNetwork net = MlpNetwork::GlorotUniform({3, 5, 4, 3}, 11);
  core::SplitMix64 data_rng(3);
  std::vector<double> x(6 * 3);
  for (double& v : x) v = 2.0 * data_rng.Uniform() - 1.0;
  const std::vector<std::int32_t> y{0, 1, 2, 1, 0, 2};
  const double alpha = 0.01;
  const core::SplitMix64 mask_rng(42);
  const auto loss = [&](const MlpNetwork& n) {
    core::SplitMix64 r = mask_rng;
    return MlpLoss(n, MlpForward(n, x, 6, dropout, &r), y, alpha);
  };
  core::SplitMix64 r = mask_rng;
  const MlpForwardCache cache = MlpForward(net, x, 6, dropout, &r);
  const MlpGradients g = MlpBackward(net, cache, y, alpha);
  double worst = 0.0;
  for (std::size_t l = 0; l < net.NumLayers(); ++l) {
    for (int which = 0; which < 2; ++which) {
      auto& params = which == 0 ? net.weights[l] : net.biases[l];
      const auto& grads = which == 0 ? g.weights[l] : g.biases[l];
      for (std::size_t i = 0; i < params.size(); ++i) {
        const double keep = params[i];
        const double step = 1e-6;
        params[i] = keep + step;
        const double up = loss(net);
        params[i] = keep - step;
        const double down = loss(net);
        params[i] = keep;
        const double numeric = (up - down) / (2 * step);
        worst = std::max(worst, std::abs(numeric - grads[i]));
        EXPECT_NEAR(grads[i], numeric, 1e-8) << "layer " << l << (which == 0 ? " weight " : " bias ") << i;
      }
    }
  }
  ::testing::Test::RecordProperty("worst_gradient_difference", underfoot::testing::Sci(worst));
}

TEST(MlpNetwork, BackwardMatchesFiniteDifferences) { CheckGradient(0.0); }
TEST(MlpNetwork, BackwardMatchesFiniteDifferencesWithDropout) { CheckGradient(0.3); }

TEST(MlpNetwork, InvertedDropoutScalesKeptUnitsAndIsOffAtInference) {
  const MlpNetwork net = MlpNetwork::GlorotUniform({4, 64, 3}, 2);
  std::vector<double> x(50 * 4);
  core::SplitMix64 data_rng(9);
  for (double& v : x) v = data_rng.Uniform();
  core::SplitMix64 rng(1);
  const double p = 0.25;
  const MlpForwardCache train = MlpForward(net, x, 50, p, &rng);
  const MlpForwardCache infer = MlpForward(net, x, 50);
  ASSERT_EQ(train.masks.size(), 1U);
  std::size_t dropped = 0;
  for (std::size_t i = 0; i < train.masks[0].size(); ++i) {
    const double m = train.masks[0][i];
    ASSERT_TRUE(m == 0.0 || m == 1.0 / (1.0 - p)) << m;
    dropped += m == 0.0 ? 1 : 0;
    EXPECT_EQ(train.activations[1][i], infer.activations[1][i] * m);
  }
  EXPECT_NEAR(static_cast<double>(dropped) / static_cast<double>(train.masks[0].size()), p, 0.03);
  EXPECT_TRUE(infer.masks[0].empty());
}

TEST(MlpClassifier, LearnsXor) {
  core::SplitMix64 rng(17);
  std::vector<double> x;
  std::vector<std::int32_t> y;
  for (std::size_t i = 0; i < 300; ++i) {
    const double a = rng.Uniform() < 0.5 ? -1.0 : 1.0, b = rng.Uniform() < 0.5 ? -1.0 : 1.0;
    x.push_back(a + 0.35 * (2 * rng.Uniform() - 1));
    x.push_back(b + 0.35 * (2 * rng.Uniform() - 1));
    y.push_back(a * b > 0 ? 1 : 0);
  }
  MlpClassifier c(MlpParams{.hidden = {16, 16}, .epochs = 80, .seed = 3});
  c.Fit(std::span<const double>(x.data(), 400), 200, 2, std::span<const std::int32_t>(y.data(), 200), 2);
  std::size_t correct = 0;
  for (std::size_t r = 200; r < 300; ++r)
    correct += c.Predict(std::span<const double>(x.data() + 2 * r, 2)) == y[r] ? 1 : 0;
  EXPECT_GE(correct, 97U);  // held-out rows
  RecordProperty("xor_test_accuracy", std::to_string(static_cast<double>(correct) / 100.0));
}

// The fixture's 3-class problem (300 train / 200 test rows, 6 features on scales 0.1..100):
// scikit-learn's MLPClassifier((32, 32), relu, adam, alpha 1e-4, batch 32, 100 epochs, no early
// stop) over 5 seeds, against ours with the same architecture, optimiser and epochs (+ dropout
// 0.05; 100 rather than the default 200 epochs keeps the test under 2 s with sanitizers).
TEST(MlpClassifier, AccuracyIsCloseToSklearnMlpClassifier) {
  const auto& pj = Fixture().at("problem");
  const auto d = detector_testing::LoadData(pj);
  double sk = 0.0;
  for (const auto& a : pj.at("sklearn_mlp_accuracy")) sk += a.get<double>();
  sk /= static_cast<double>(pj.at("sklearn_mlp_accuracy").size());
  double ours = 0.0;
  const std::size_t seeds = 1;
  for (std::uint64_t seed = 1; seed <= seeds; ++seed) {
    MlpClassifier c(MlpParams{.epochs = 100, .seed = seed});
    c.Fit(d.train_x, d.TrainRows(), d.dim, d.train_y, d.num_classes);
    std::size_t correct = 0;
    for (std::size_t r = 0; r < d.TestRows(); ++r) correct += c.Predict(d.TestRow(r)) == d.test_y[r] ? 1 : 0;
    ours += static_cast<double>(correct) / static_cast<double>(d.TestRows());
  }
  ours /= static_cast<double>(seeds);
  std::cout << "[ mlp ] test accuracy: Underfoot " << ours << " (" << seeds << " seed), sklearn MLPClassifier " << sk
            << " (mean of 5 seeds)\n";
  RecordProperty("underfoot_accuracy", std::to_string(ours));
  RecordProperty("sklearn_accuracy", std::to_string(sk));
  EXPECT_NEAR(ours, sk, 0.04);
}

TEST(MlpClassifier, DeterministicForASeed) {
  const auto d = detector_testing::LoadData(Fixture().at("problem"));
  const MlpParams p{.hidden = {8}, .epochs = 5, .seed = 9};
  MlpClassifier a(p), b(p), c(MlpParams{.hidden = {8}, .epochs = 5, .seed = 10});
  a.Fit(d.train_x, d.TrainRows(), d.dim, d.train_y, d.num_classes);
  b.Fit(d.train_x, d.TrainRows(), d.dim, d.train_y, d.num_classes);
  c.Fit(d.train_x, d.TrainRows(), d.dim, d.train_y, d.num_classes);
  EXPECT_EQ(a.ToJson(), b.ToJson());
  EXPECT_NE(a.ToJson()["weights"], c.ToJson()["weights"]);
}

TEST(MlpClassifier, ParametersAreCheckedNamingTheField) {
  const std::vector<double> x{0, 1, 2, 3};
  const std::vector<std::int32_t> y{0, 1, 0, 1};
  const auto error_of = [&](const MlpParams& p) -> std::string {
    try {
      MlpClassifier(p).Fit(x, 4, 1, y, 2);
    } catch (const std::invalid_argument& e) {
      return e.what();
    }
    return "";
  };
  EXPECT_NE(error_of(MlpParams{.dropout = 1.0}).find("params.dropout = 1 must be in [0, 1)"), std::string::npos);
  EXPECT_NE(error_of(MlpParams{.hidden = {4, 0}}).find("params.hidden[1] = 0"), std::string::npos);
  EXPECT_NE(error_of(MlpParams{.learning_rate = 0.0}).find("params.learning_rate"), std::string::npos);
  EXPECT_NE(error_of(MlpParams{.beta2 = 1.0}).find("params.beta2"), std::string::npos);
  EXPECT_NE(error_of(MlpParams{.alpha = -1.0}).find("params.alpha"), std::string::npos);
  EXPECT_NE(error_of(MlpParams{.batch_size = 0}).find("params.batch_size"), std::string::npos);
  EXPECT_NE(error_of(MlpParams{.epochs = 0}).find("params.epochs"), std::string::npos);
  // The loader checks the same (and the layer sizes).
  MlpClassifier c(MlpParams{.hidden = {3}, .epochs = 2});
  c.Fit(x, 4, 1, y, 2);
  nlohmann::json j = c.ToJson();
  j["params"]["dropout"] = 2.0;
  try {
    ClassifierFromJson(j);
    ADD_FAILURE() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("params.dropout = 2"), std::string::npos) << e.what();
  }
  j = c.ToJson();
  j["weights"][1].erase(0);
  try {
    ClassifierFromJson(j);
    ADD_FAILURE() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("'weights[1]' has 5 elements, expected 6"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace underfoot::models::train
