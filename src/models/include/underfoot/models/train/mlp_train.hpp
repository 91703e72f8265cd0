#pragma once
/// Host-side multilayer perceptron (fully connected, ReLU hidden layers, softmax output) trained
/// with Adam on the softmax cross-entropy, our own code (no library). The layout and the
/// defaults follow scikit-learn's MLPClassifier (coefs_[l] is fan_in x fan_out, Glorot-uniform
/// initialisation, L2 term alpha / (2 n_batch) ||W||^2, Adam 1e-3 / 0.9 / 0.999 / 1e-8,
/// minibatches of 32), plus inverted dropout on the hidden activations (training only).
///
/// References cited by the formulas below:
///  - [KB15] D. P. Kingma, J. Ba, "Adam: A method for stochastic optimization", ICLR 2015,
///    Algorithm 1.
///  - [GB10] X. Glorot, Y. Bengio, "Understanding the difficulty of training deep feedforward
///    neural networks", AISTATS 2010, eq. 16 (normalised initialisation).
///  - [S+14] N. Srivastava, G. Hinton, A. Krizhevsky, I. Sutskever, R. Salakhutdinov, "Dropout: a
///    simple way to prevent neural networks from overfitting", JMLR 15, 2014 (section 4 for the
///    masks; the "inverted" form scales kept units by 1 / (1 - p) during training, so inference
///    uses the weights as they are, which is equivalent to the paper's test-time scaling by 1 - p).
///  - [Bis06] C. M. Bishop, "Pattern Recognition and Machine Learning", 2006, eq. 4.104-4.109
///    (softmax, cross-entropy, gradient y - t) and section 5.3 (back-propagation).
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "underfoot/core/random.hpp"
#include "underfoot/models/train/random_forest_train.hpp"  // FitProgress

namespace underfoot::models::train {

struct MlpParams {
  /// Units of each hidden layer (ReLU), in order; may be empty (then the net is a softmax
  /// regression). Every size >= 1.
  std::vector<std::size_t> hidden = {32, 32};
  /// Inverted-dropout probability of every hidden unit during training, in [0, 1).
  double dropout = 0.05;
  /// Adam step size and moment decay rates, epsilon [KB15] (sklearn's defaults).
  double learning_rate = 1e-3;
  double beta1 = 0.9;
  double beta2 = 0.999;
  double epsilon = 1e-8;
  /// L2 penalty alpha (sklearn's: alpha / (2 n_batch) ||W||^2 per minibatch, biases free), >= 0.
  double alpha = 1e-4;
  /// Rows per minibatch (the last one of an epoch may be smaller), >= 1; capped at the rows.
  std::size_t batch_size = 32;
  /// Passes over the (reshuffled) training rows, >= 1. No early stopping.
  std::size_t epochs = 200;
  /// z-score the inputs with ColumnStandardisation (fit_input.hpp), stored in the model.
  bool standardize = true;
  /// Seeds the initialisation, the per-epoch shuffles and the dropout masks (SplitMix64).
  std::uint64_t seed = 1;

  bool operator==(const MlpParams&) const = default;
};

/// Throws std::invalid_argument naming the first parameter out of range
/// ("TrainMlp: params.dropout = 1 must be in [0, 1)"); `where` starts the message.
void ValidateMlpParams(const char* where, const MlpParams& params);
/// Units of one hidden layer, at most (ValidateMlpParams; a model file's layer is sized by it).
inline constexpr std::size_t kMaxMlpLayerUnits = 65536;

/// The network's parameters: layer l maps sizes[l] inputs to sizes[l + 1] outputs with
/// weights[l] (row-major sizes[l] x sizes[l + 1], sklearn's coefs_[l]) and biases[l]
/// (sizes[l + 1], sklearn's intercepts_[l]). Hidden layers use ReLU, the last one softmax.
struct MlpNetwork {
  std::vector<std::size_t> sizes;  // input, hidden..., output
  std::vector<std::vector<double>> weights;
  std::vector<std::vector<double>> biases;

  [[nodiscard]] std::size_t NumLayers() const { return weights.size(); }
  [[nodiscard]] std::size_t NumInputs() const { return sizes.empty() ? 0 : sizes.front(); }
  [[nodiscard]] std::size_t NumOutputs() const { return sizes.empty() ? 0 : sizes.back(); }
  /// Zero weights and biases of the given layer sizes (at least input and output).
  static MlpNetwork Zeros(std::vector<std::size_t> sizes);
  /// Glorot-uniform initialisation [GB10] as sklearn's: W, b ~ U(-r, r), r = sqrt(6 / (fan_in + fan_out)).
  static MlpNetwork GlorotUniform(std::vector<std::size_t> sizes, std::uint64_t seed);
};

/// Activations of a forward pass over a batch (row-major, batch rows each).
struct MlpForwardCache {
  std::size_t batch = 0;
  /// activations[0] = the input; activations[l + 1] = output of layer l (after ReLU and dropout
  /// for hidden layers, the softmax probabilities for the last one).
  std::vector<std::vector<double>> activations;
  /// The dropout multipliers of every hidden layer (0 or 1 / (1 - p)); empty without dropout.
  std::vector<std::vector<double>> masks;
};

/// Gradients of the minibatch loss, shaped as the network.
struct MlpGradients {
  std::vector<std::vector<double>> weights;
  std::vector<std::vector<double>> biases;
};

/// Adam's state [KB15]: the step t and the first and second moment estimates of every parameter.
struct AdamState {
  std::uint64_t t = 0;
  MlpGradients m, v;
};

/// Forward pass over `batch` row-major input rows. With `dropout` > 0 and an rng, each hidden
/// activation is kept with probability 1 - p and scaled by 1 / (1 - p) (inverted dropout,
/// [S+14]); with dropout 0 or rng null it is the inference pass.
MlpForwardCache MlpForward(const MlpNetwork& net, std::span<const double> x, std::size_t batch, double dropout = 0.0,
                           core::SplitMix64* rng = nullptr);

/// The minibatch loss of sklearn's MLPClassifier: mean cross-entropy -1/B sum_i log p_{i, y_i}
/// plus alpha / (2 B) sum_l ||W_l||^2 (biases not penalised), with p from `cache` (probabilities
/// clipped below at 1e-300 inside the log).
double MlpLoss(const MlpNetwork& net, const MlpForwardCache& cache, std::span<const std::int32_t> y, double alpha);

/// Back-propagation of MlpLoss through `cache` (same masks): dL/dW_l, dL/db_l.
MlpGradients MlpBackward(const MlpNetwork& net, const MlpForwardCache& cache, std::span<const std::int32_t> y,
                         double alpha);

/// One Adam update of every weight and bias [KB15, Algorithm 1]; increments state.t (a fresh
/// state is sized on first use).
void MlpAdamStep(MlpNetwork& net, const MlpGradients& grad, AdamState& state, const MlpParams& params);

/// A fitted MLP classifier: the standardisation, the classes the output units stand for, and the net.
struct MlpModel {
  std::size_t dim = 0;
  std::size_t num_classes = 0;
  /// z = (x - mean) / scale; empty without standardisation.
  std::vector<double> mean, scale;
  /// The classes with training rows, ascending: output unit u is class classes[u]. A class
  /// without rows has no unit (probability 0). One trained class: no network (probability 1).
  std::vector<std::int32_t> classes;
  MlpNetwork net;
  /// Mean training loss of the last epoch (for information).
  double final_loss = 0.0;
};

/// Trains on row-major X (rows x dim): ValidateFitInput, then epochs of shuffled minibatches,
/// each MlpForward (with dropout) -> MlpBackward -> MlpAdamStep. Deterministic for a seed.
/// progress: (epoch, epochs) after each epoch.
MlpModel TrainMlp(std::span<const double> X_row_major, std::size_t rows, std::size_t dim,
                  std::span<const std::int32_t> y, std::size_t num_classes, const MlpParams& params = {},
                  const FitProgress& progress = {});

/// Writes num_classes probabilities into out and returns the argmax (ties to the smallest class).
/// Allocation-free for nets whose layers have at most 256 units, else one allocation.
std::int32_t MlpPredictProba(const MlpModel& model, std::span<const double> x, std::span<double> out);

}  // namespace underfoot::models::train
