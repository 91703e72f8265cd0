#include "underfoot/models/train/mlp_train.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <numeric>
#include <stdexcept>

#include "underfoot/models/train/class_map.hpp"
#include "underfoot/models/train/fit_input.hpp"

namespace underfoot::models::train {
namespace {

constexpr std::size_t kStackUnits = 256;

/// out (rows x n_out) = in (rows x n_in) W (n_in x n_out) + 1 b^T, all row-major.
void Affine(const double* in, std::size_t rows, std::size_t n_in, const std::vector<double>& w,
            const std::vector<double>& b, std::size_t n_out, double* out) {
  for (std::size_t i = 0; i < rows; ++i) {
    double* z = out + i * n_out;
    std::copy(b.begin(), b.end(), z);
    const double* a = in + i * n_in;
    for (std::size_t k = 0; k < n_in; ++k) {
      const double ak = a[k];
      if (ak == 0.0) continue;  // ReLU zeros and dropped units contribute nothing
      const double* wk = w.data() + k * n_out;
      for (std::size_t o = 0; o < n_out; ++o) z[o] += ak * wk[o];
    }
  }
}

// The softmax of a prediction as this model has always computed it: the maximum of the outputs
// from the first, the predicted class the largest probability (class_map.hpp, SoftmaxVariant).
constexpr SoftmaxVariant kMlpSoftmax{SoftmaxVariant::MaxFrom::kFirstScore, SoftmaxVariant::ArgmaxOf::kProbabilities};

MlpGradients ZerosLike(const MlpNetwork& net) {
  MlpGradients g;
  for (std::size_t l = 0; l < net.NumLayers(); ++l) {
    g.weights.emplace_back(net.weights[l].size(), 0.0);
    g.biases.emplace_back(net.biases[l].size(), 0.0);
  }
  return g;
}

}  // namespace

void ValidateMlpParams(const char* where, const MlpParams& p) {
  const auto fail = [&](const char* name, double v, const char* rule) {
    throw std::invalid_argument(fmt::format("{}: params.{} = {} must be {}", where, name, v, rule));
  };
  for (std::size_t l = 0; l < p.hidden.size(); ++l) {
    if (p.hidden[l] == 0 || p.hidden[l] > kMaxMlpLayerUnits) {
      throw std::invalid_argument(
          fmt::format("{}: params.hidden[{}] = {} must be in 1..{}", where, l, p.hidden[l], kMaxMlpLayerUnits));
    }
  }
  if (!(p.dropout >= 0.0 && p.dropout < 1.0)) fail("dropout", p.dropout, "in [0, 1)");
  if (!(p.learning_rate > 0.0) || !std::isfinite(p.learning_rate))
    fail("learning_rate", p.learning_rate, "a finite number > 0");
  if (!(p.beta1 >= 0.0 && p.beta1 < 1.0)) fail("beta1", p.beta1, "in [0, 1)");
  if (!(p.beta2 >= 0.0 && p.beta2 < 1.0)) fail("beta2", p.beta2, "in [0, 1)");
  if (!(p.epsilon > 0.0) || !std::isfinite(p.epsilon)) fail("epsilon", p.epsilon, "a finite number > 0");
  if (!(p.alpha >= 0.0) || !std::isfinite(p.alpha)) fail("alpha", p.alpha, "a finite number >= 0");
  if (p.batch_size == 0) throw std::invalid_argument(fmt::format("{}: params.batch_size = 0 must be >= 1", where));
  if (p.epochs == 0) throw std::invalid_argument(fmt::format("{}: params.epochs = 0 must be >= 1", where));
}

MlpNetwork MlpNetwork::Zeros(std::vector<std::size_t> sizes) {
  MlpNetwork net;
  net.sizes = std::move(sizes);
  for (std::size_t l = 0; l + 1 < net.sizes.size(); ++l) {
    net.weights.emplace_back(net.sizes[l] * net.sizes[l + 1], 0.0);
    net.biases.emplace_back(net.sizes[l + 1], 0.0);
  }
  return net;
}

MlpNetwork MlpNetwork::GlorotUniform(std::vector<std::size_t> sizes, std::uint64_t seed) {
  MlpNetwork net = Zeros(std::move(sizes));
  core::SplitMix64 rng(seed);
  for (std::size_t l = 0; l < net.NumLayers(); ++l) {
    /// [GB10, eq. 16]: W ~ U(-r, r), r = sqrt(6 / (fan_in + fan_out)); sklearn draws the biases
    /// from the same interval (MLPClassifier._init_coef), and so do we.
    const double r = std::sqrt(6.0 / static_cast<double>(net.sizes[l] + net.sizes[l + 1]));
    for (double& w : net.weights[l]) w = r * (2.0 * rng.Uniform() - 1.0);
    for (double& b : net.biases[l]) b = r * (2.0 * rng.Uniform() - 1.0);
  }
  return net;
}

MlpForwardCache MlpForward(const MlpNetwork& net, std::span<const double> x, std::size_t batch, double dropout,
                           core::SplitMix64* rng) {
  MlpForwardCache c;
  c.batch = batch;
  c.activations.emplace_back(x.begin(), x.begin() + static_cast<std::ptrdiff_t>(batch * net.NumInputs()));
  const bool drop = dropout > 0.0 && rng != nullptr;
  const double keep_scale = drop ? 1.0 / (1.0 - dropout) : 1.0;
  for (std::size_t l = 0; l < net.NumLayers(); ++l) {
    const std::size_t n_in = net.sizes[l], n_out = net.sizes[l + 1];
    std::vector<double> a(batch * n_out);
    /// z = a_prev W + b [Bis06, eq. 5.62 in matrix form].
    Affine(c.activations[l].data(), batch, n_in, net.weights[l], net.biases[l], n_out, a.data());
    if (l + 1 < net.NumLayers()) {
      /// Hidden: ReLU a = max(0, z); inverted dropout [S+14]: a *= m, m = 1[u >= p] / (1 - p),
      /// u ~ U[0, 1), so E[m] = 1 and inference uses the weights unchanged.
      std::vector<double> mask;
      if (drop) mask.resize(a.size());
      for (std::size_t i = 0; i < a.size(); ++i) {
        a[i] = std::max(a[i], 0.0);
        if (drop) {
          mask[i] = rng->Uniform() >= dropout ? keep_scale : 0.0;
          a[i] *= mask[i];
        }
      }
      c.masks.push_back(std::move(mask));
    } else {
      /// Output: softmax of each row, max-shifted for range [Bis06, eq. 4.104] (class_map.hpp).
      for (std::size_t i = 0; i < batch; ++i) SoftmaxInPlace(std::span<double>(a.data() + i * n_out, n_out));
    }
    c.activations.push_back(std::move(a));
  }
  return c;
}

double MlpLoss(const MlpNetwork& net, const MlpForwardCache& cache, std::span<const std::int32_t> y, double alpha) {
  const std::size_t k = net.NumOutputs();
  const std::vector<double>& p = cache.activations.back();
  const auto b = static_cast<double>(cache.batch);
  /// L = -1/B sum_i log p_{i, y_i} + alpha / (2 B) sum_l ||W_l||_F^2: the cross-entropy of
  /// [Bis06, eq. 4.108] averaged over the batch, plus sklearn's L2 term (MLPClassifier._backprop).
  double loss = 0.0;
  for (std::size_t i = 0; i < cache.batch; ++i) {
    loss -= std::log(std::max(p[i * k + static_cast<std::size_t>(y[i])], 1e-300));
  }
  loss /= b;
  double squares = 0.0;
  for (const auto& w : net.weights) {
    for (const double v : w) squares += v * v;
  }
  return loss + alpha / (2.0 * b) * squares;
}

MlpGradients MlpBackward(const MlpNetwork& net, const MlpForwardCache& cache, std::span<const std::int32_t> y,
                         double alpha) {
  const std::size_t batch = cache.batch;
  const auto b = static_cast<double>(batch);
  MlpGradients g = ZerosLike(net);
  /// Output layer: dL/dz_ic = (p_ic - t_ic) / B, t the one-hot of y: the softmax cross-entropy
  /// gradient [Bis06, eq. 4.109].
  const std::size_t k = net.NumOutputs();
  std::vector<double> delta = cache.activations.back();
  for (std::size_t i = 0; i < batch; ++i) delta[i * k + static_cast<std::size_t>(y[i])] -= 1.0;
  for (double& d : delta) d /= b;
  for (std::size_t l = net.NumLayers(); l-- > 0;) {
    const std::size_t n_in = net.sizes[l], n_out = net.sizes[l + 1];
    const std::vector<double>& a = cache.activations[l];
    /// dL/dW_l = a_{l}^T delta + (alpha / B) W_l,  dL/db_l = sum_i delta_i [Bis06, eq. 5.53 and
    /// 5.67; the penalty's derivative].
    std::vector<double>& gw = g.weights[l];
    for (std::size_t i = 0; i < batch; ++i) {
      const double* ai = a.data() + i * n_in;
      const double* di = delta.data() + i * n_out;
      for (std::size_t kk = 0; kk < n_in; ++kk) {
        const double aik = ai[kk];
        if (aik == 0.0) continue;
        double* row = gw.data() + kk * n_out;
        for (std::size_t o = 0; o < n_out; ++o) row[o] += aik * di[o];
      }
      for (std::size_t o = 0; o < n_out; ++o) g.biases[l][o] += di[o];
    }
    for (std::size_t q = 0; q < gw.size(); ++q) gw[q] += alpha / b * net.weights[l][q];
    if (l == 0) break;
    /// Back-propagation [Bis06, eq. 5.56]: dL/dz_{l-1} = (delta W_l^T) * relu'(z_{l-1}) * m, with
    /// relu' = 1[z > 0] and m the dropout multiplier; since a = relu(z) m, 1[a > 0] = 1[z > 0] 1[m > 0].
    const std::vector<double>& mask = cache.masks[l - 1];
    std::vector<double> prev(batch * n_in, 0.0);
    for (std::size_t i = 0; i < batch; ++i) {
      const double* di = delta.data() + i * n_out;
      for (std::size_t kk = 0; kk < n_in; ++kk) {
        if (!(a[i * n_in + kk] > 0.0)) continue;
        const double* wk = net.weights[l].data() + kk * n_out;
        double s = 0.0;
        for (std::size_t o = 0; o < n_out; ++o) s += di[o] * wk[o];
        prev[i * n_in + kk] = mask.empty() ? s : s * mask[i * n_in + kk];
      }
    }
    delta = std::move(prev);
  }
  return g;
}

void MlpAdamStep(MlpNetwork& net, const MlpGradients& grad, AdamState& s, const MlpParams& p) {
  if (s.m.weights.empty()) {
    s.m = ZerosLike(net);
    s.v = ZerosLike(net);
  }
  ++s.t;
  const auto t = static_cast<double>(s.t);
  const double c1 = 1.0 - std::pow(p.beta1, t);
  const double c2 = 1.0 - std::pow(p.beta2, t);
  const auto update = [&](std::vector<double>& theta, const std::vector<double>& g, std::vector<double>& m,
                          std::vector<double>& v) {
    for (std::size_t i = 0; i < theta.size(); ++i) {
      /// [KB15, Algorithm 1]: m_t = b1 m_{t-1} + (1 - b1) g_t;  v_t = b2 v_{t-1} + (1 - b2) g_t^2;
      /// m^_t = m_t / (1 - b1^t);  v^_t = v_t / (1 - b2^t);  theta_t = theta_{t-1} - lr m^_t / (sqrt(v^_t) + eps).
      m[i] = p.beta1 * m[i] + (1.0 - p.beta1) * g[i];
      v[i] = p.beta2 * v[i] + (1.0 - p.beta2) * g[i] * g[i];
      const double m_hat = m[i] / c1;
      const double v_hat = v[i] / c2;
      theta[i] -= p.learning_rate * m_hat / (std::sqrt(v_hat) + p.epsilon);
    }
  };
  for (std::size_t l = 0; l < net.NumLayers(); ++l) {
    update(net.weights[l], grad.weights[l], s.m.weights[l], s.v.weights[l]);
    update(net.biases[l], grad.biases[l], s.m.biases[l], s.v.biases[l]);
  }
}

MlpModel TrainMlp(std::span<const double> X, std::size_t rows, std::size_t dim, std::span<const std::int32_t> y,
                  std::size_t num_classes, const MlpParams& params, const FitProgress& progress) {
  constexpr const char* kWhere = "TrainMlp";
  ValidateFitInput(kWhere, X, rows, dim, y, num_classes);
  ValidateMlpParams(kWhere, params);
  MlpModel m;
  const ClassMap map = StartTraining(m, dim, y, num_classes);
  std::vector<double> z(X.begin(), X.end());
  if (params.standardize) {
    m.mean.resize(dim);
    m.scale.resize(dim);
    for (std::size_t j = 0; j < dim; ++j) ColumnStandardisation(X, rows, dim, j, m.mean[j], m.scale[j]);
    for (std::size_t i = 0; i < rows; ++i) {
      for (std::size_t j = 0; j < dim; ++j) z[i * dim + j] = (z[i * dim + j] - m.mean[j]) / m.scale[j];
    }
  }
  if (m.classes.size() == 1) {
    if (progress) progress(params.epochs, params.epochs);
    return m;  // one class: probability 1, no network
  }
  std::vector<std::size_t> sizes{dim};
  sizes.insert(sizes.end(), params.hidden.begin(), params.hidden.end());
  sizes.push_back(m.classes.size());
  m.net = MlpNetwork::GlorotUniform(sizes, params.seed);
  core::SplitMix64 rng(params.seed ^ 0x6D6C705F74726169ULL);  // shuffles and dropout masks
  AdamState adam;
  std::vector<std::size_t> order(rows);
  std::iota(order.begin(), order.end(), std::size_t{0});
  const std::size_t batch_size = std::min(params.batch_size, rows);
  std::vector<double> xb(batch_size * dim);
  std::vector<std::int32_t> yb(batch_size);
  for (std::size_t epoch = 0; epoch < params.epochs; ++epoch) {
    for (std::size_t i = rows; i > 1; --i) std::swap(order[i - 1], order[rng.UniformIndex(i)]);  // Fisher-Yates
    double loss_sum = 0.0;
    for (std::size_t start = 0; start < rows; start += batch_size) {
      const std::size_t nb = std::min(batch_size, rows - start);
      for (std::size_t r = 0; r < nb; ++r) {
        const std::size_t i = order[start + r];
        std::copy_n(z.data() + i * dim, dim, xb.data() + r * dim);
        yb[r] = map.Output(y[i]);
      }
      const std::span<const std::int32_t> ys(yb.data(), nb);
      const MlpForwardCache cache =
          MlpForward(m.net, std::span<const double>(xb.data(), nb * dim), nb, params.dropout, &rng);
      loss_sum += MlpLoss(m.net, cache, ys, params.alpha) * static_cast<double>(nb);
      MlpAdamStep(m.net, MlpBackward(m.net, cache, ys, params.alpha), adam, params);
    }
    // Flush subnormal parameters and Adam moments to zero once per epoch: weights of dead units
    // decay under the L2 term towards 0 and go subnormal, which slowed later epochs about 6x and
    // single-sample predict 5x (2.0 against 0.4 us; measured by bench/compare_wheel_energy.py).
    // A subnormal is below 2.2e-308, so flushing moves no output by a representable amount.
    for (auto* group :
         {&m.net.weights, &m.net.biases, &adam.m.weights, &adam.m.biases, &adam.v.weights, &adam.v.biases})
      for (auto& layer : *group)
        for (double& w : layer)
          if (std::fpclassify(w) == FP_SUBNORMAL) w = 0.0;
    m.final_loss = loss_sum / static_cast<double>(rows);
    if (!std::isfinite(m.final_loss)) {
      throw std::runtime_error(
          fmt::format("{}: the training loss diverged at epoch {} (lower params.learning_rate)", kWhere, epoch));
    }
    if (progress) progress(epoch + 1, params.epochs);
  }
  return m;
}

std::int32_t MlpPredictProba(const MlpModel& m, std::span<const double> x, std::span<double> out) {
  if (const auto only = StartPrediction(m.classes, m.num_classes, out)) return *only;
  const MlpNetwork& net = m.net;
  const std::size_t widest = *std::max_element(net.sizes.begin(), net.sizes.end());
  std::array<double, 2 * kStackUnits> stack{};
  std::vector<double> heap;
  double* a = stack.data();
  double* b = stack.data() + kStackUnits;
  if (widest > kStackUnits) {
    heap.resize(2 * widest);
    a = heap.data();
    b = heap.data() + widest;
  }
  for (std::size_t j = 0; j < m.dim; ++j) a[j] = m.mean.empty() ? x[j] : (x[j] - m.mean[j]) / m.scale[j];
  for (std::size_t l = 0; l < net.NumLayers(); ++l) {
    Affine(a, 1, net.sizes[l], net.weights[l], net.biases[l], net.sizes[l + 1], b);
    if (l + 1 < net.NumLayers()) {
      for (std::size_t o = 0; o < net.sizes[l + 1]; ++o) b[o] = std::max(b[o], 0.0);
    }
    std::swap(a, b);
  }
  return SoftmaxToClasses(m.classes, std::span<double>(a, m.classes.size()), kMlpSoftmax, out);
}

}  // namespace underfoot::models::train
