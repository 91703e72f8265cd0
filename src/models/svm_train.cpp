#include "underfoot/models/train/svm_train.hpp"

#include <fmt/format.h>
#include <libsvm/svm.h>

#include <algorithm>
#include <climits>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <mutex>
#include <stdexcept>

#include "underfoot/core/compensated_sum.hpp"
#include "underfoot/models/train/fit_input.hpp"

// libsvm reports progress through a print function; an empty one silences it.
extern "C" {
static void UnderfootSilentLibsvmPrint(const char* /*message*/) {}
}

namespace underfoot::models::train {
namespace {

// One lock for every svm_train with probabilities: their cross-validation draws from the C
// library's rand(). The print function, a libsvm global, is set once.
std::mutex& LibsvmTrainMutex() {
  static std::mutex m;
  return m;
}

struct ModelDeleter {
  void operator()(svm_model* m) const { svm_free_and_destroy_model(&m); }
};

// srand takes an unsigned int: fold the high half of the seed into the low half.
unsigned SeedForSrand(std::uint64_t seed) { return static_cast<unsigned>((seed ^ (seed >> 32U)) & 0xFFFFFFFFULL); }

// sklearn's gamma="scale": 1 / (dim * Var(Z)) over all entries of Z, 1 if that variance is 0.
double ScaleGamma(std::span<const double> Z, std::size_t dim) {
  core::CompensatedSum sum;
  for (const double v : Z) sum.Add(v);
  const double mean = sum.Value() / static_cast<double>(Z.size());
  core::CompensatedSum squares;
  for (const double v : Z) squares.Add((v - mean) * (v - mean));
  const double var = squares.Value() / static_cast<double>(Z.size());
  const double gamma = var != 0.0 ? 1.0 / (static_cast<double>(dim) * var) : 1.0;
  return std::isfinite(gamma) && gamma > 0.0 ? gamma : 1.0;
}

// Dense svm_node rows: indices 1..dim, then the -1 terminator.
void WriteNodes(std::span<const double> z, svm_node* nodes) {
  for (std::size_t j = 0; j < z.size(); ++j) nodes[j] = svm_node{static_cast<int>(j + 1), z[j]};
  nodes[z.size()] = svm_node{-1, 0.0};
}

}  // namespace

void ValidateSvmParams(const char* where, const SvmParams& p) {
  const auto check = [&](const char* name, double v, bool zero_ok) {
    if (!std::isfinite(v) || v < 0.0 || (!zero_ok && v == 0.0)) {
      throw std::invalid_argument(
          fmt::format("{}: params.{} = {} must be a finite number {}", where, name, v, zero_ok ? ">= 0" : "> 0"));
    }
  };
  check("C", p.C, false);
  check("gamma", p.gamma, true);
  check("cache_mb", p.cache_mb, false);
  check("tolerance", p.tolerance, false);
}

SvmModel TrainSvm(std::span<const double> X_row_major, std::size_t rows, std::size_t dim,
                  std::span<const std::int32_t> y, std::size_t num_classes, const SvmParams& params) {
  constexpr const char* kWhere = "TrainSvm";
  ValidateFitInput(kWhere, X_row_major, rows, dim, y, num_classes);
  ValidateSvmParams(kWhere, params);
  constexpr auto kIntMax = static_cast<std::size_t>(INT_MAX);
  if (rows > kIntMax || dim >= kIntMax || num_classes > kIntMax) {
    throw std::invalid_argument(fmt::format("{}: rows = {}, dim = {}, num_classes = {}: libsvm indexes them with int",
                                            kWhere, rows, dim, num_classes));
  }

  SvmModel m;
  m.dim = dim;
  m.num_classes = num_classes;
  std::vector<double> z(X_row_major.begin(), X_row_major.end());
  if (params.standardize) {
    m.mean.resize(dim);
    m.scale.resize(dim);
    for (std::size_t j = 0; j < dim; ++j) ColumnStandardisation(X_row_major, rows, dim, j, m.mean[j], m.scale[j]);
    for (std::size_t i = 0; i < rows; ++i) {
      for (std::size_t j = 0; j < dim; ++j) z[i * dim + j] = (z[i * dim + j] - m.mean[j]) / m.scale[j];
    }
  }
  m.kernel_gamma = params.gamma > 0.0 ? params.gamma : ScaleGamma(z, dim);

  // Rows grouped by class (stable): libsvm orders its labels by first appearance, so they come
  // out ascending, and each pair's sub-problem holds its rows in the order scikit-learn uses.
  std::vector<std::size_t> count(num_classes, 0);
  for (const std::int32_t c : y) ++count[static_cast<std::size_t>(c)];
  for (std::size_t c = 0; c < num_classes; ++c) {
    if (count[c] > 0) m.label.push_back(static_cast<std::int32_t>(c));
  }
  if (m.label.size() == 1) {
    m.n_sv.assign(1, 0);
    return m;  // one class: predicted with probability 1, no libsvm model
  }
  std::vector<std::size_t> order(rows);
  {
    std::vector<std::size_t> next(num_classes, 0);
    for (std::size_t c = 1; c < num_classes; ++c) next[c] = next[c - 1] + count[c - 1];
    for (std::size_t i = 0; i < rows; ++i) order[next[static_cast<std::size_t>(y[i])]++] = i;
  }
  std::vector<svm_node> nodes(rows * (dim + 1));
  std::vector<svm_node*> x(rows);
  std::vector<double> labels(rows);
  for (std::size_t r = 0; r < rows; ++r) {
    const std::size_t i = order[r];
    x[r] = nodes.data() + r * (dim + 1);
    WriteNodes(std::span<const double>(z.data() + i * dim, dim), x[r]);
    labels[r] = static_cast<double>(y[i]);
  }
  svm_problem problem{static_cast<int>(rows), labels.data(), x.data()};
  svm_parameter param{};
  param.svm_type = C_SVC;
  param.kernel_type = RBF;
  param.degree = 3;
  param.gamma = m.kernel_gamma;
  param.coef0 = 0.0;
  param.cache_size = params.cache_mb;
  param.eps = params.tolerance;
  param.C = params.C;
  param.nr_weight = 0;
  param.weight_label = nullptr;
  param.weight = nullptr;
  param.nu = 0.5;
  param.p = 0.1;
  param.shrinking = 1;
  param.probability = params.probability ? 1 : 0;
  if (const char* error = svm_check_parameter(&problem, &param)) {
    throw std::invalid_argument(fmt::format("{}: libsvm refuses the parameters: {}", kWhere, error));
  }

  std::unique_ptr<svm_model, ModelDeleter> trained;
  static std::once_flag silence_once;
  std::call_once(silence_once, [] { svm_set_print_string_function(&UnderfootSilentLibsvmPrint); });
  if (params.probability) {
    const std::lock_guard lock(LibsvmTrainMutex());
    std::srand(SeedForSrand(params.seed));
    trained.reset(svm_train(&problem, &param));
  } else {
    // Without probabilities svm_train draws no random numbers (its C-SVC solver is deterministic),
    // so fits run in parallel; the CV grid search depends on it.
    trained.reset(svm_train(&problem, &param));
  }
  if (trained == nullptr) throw std::runtime_error(fmt::format("{}: svm_train returned no model", kWhere));

  // Copy the model out (its SV rows point into `nodes`, which goes away with this function).
  const svm_model& t = *trained;
  const std::size_t k = m.label.size();
  if (t.nr_class < 0 || static_cast<std::size_t>(t.nr_class) != k) {
    throw std::logic_error(fmt::format("{}: libsvm found {} classes, expected {}", kWhere, t.nr_class, k));
  }
  for (std::size_t c = 0; c < k; ++c) {
    if (t.label[c] != m.label[c]) {
      throw std::logic_error(
          fmt::format("{}: libsvm's label[{}] = {}, expected {}", kWhere, c, t.label[c], m.label[c]));
    }
  }
  const auto l = static_cast<std::size_t>(t.l);
  m.n_sv.assign(t.nSV, t.nSV + k);
  m.support_vectors.assign(l * dim, 0.0);
  for (std::size_t s = 0; s < l; ++s) {
    for (const svm_node* n = t.SV[s]; n->index != -1; ++n) {
      m.support_vectors[s * dim + static_cast<std::size_t>(n->index - 1)] = n->value;
    }
  }
  m.sv_coef.resize((k - 1) * l);
  for (std::size_t r = 0; r + 1 < k; ++r)
    std::copy(t.sv_coef[r], t.sv_coef[r] + l, m.sv_coef.begin() + static_cast<std::ptrdiff_t>(r * l));
  const std::size_t pairs = m.NumPairs();
  m.rho.assign(t.rho, t.rho + pairs);
  if (params.probability) {
    if (t.probA == nullptr || t.probB == nullptr)
      throw std::logic_error(fmt::format("{}: libsvm fitted no Platt sigmoids", kWhere));
    m.prob_a.assign(t.probA, t.probA + pairs);
    m.prob_b.assign(t.probB, t.probB + pairs);
  }
  return m;
}

// ---- SvmPredictor

struct SvmPredictor::Impl {
  std::size_t dim = 0;
  std::size_t num_classes = 0;
  std::vector<double> mean, scale;
  std::vector<svm_node> nodes;  // l x (dim + 1)
  std::vector<svm_node*> sv;
  std::vector<double> sv_coef;
  std::vector<double*> coef_rows;
  std::vector<double> rho, prob_a, prob_b;
  std::vector<int> label, n_sv;
  svm_model model{};

  // x standardised, as dense svm_node rows.
  std::vector<svm_node> Query(std::span<const double> x) const {
    std::vector<svm_node> q(dim + 1);
    for (std::size_t j = 0; j < dim; ++j) {
      q[j] = svm_node{static_cast<int>(j + 1), mean.empty() ? x[j] : (x[j] - mean[j]) / scale[j]};
    }
    q[dim] = svm_node{-1, 0.0};
    return q;
  }
};

SvmPredictor::SvmPredictor() = default;
SvmPredictor::SvmPredictor(SvmPredictor&&) noexcept = default;
SvmPredictor& SvmPredictor::operator=(SvmPredictor&&) noexcept = default;
SvmPredictor::~SvmPredictor() = default;  // the arrays are the Impl's own (free_sv = 0): nothing for libsvm to free

SvmPredictor::SvmPredictor(const SvmModel& m) : impl_(std::make_unique<Impl>()) {
  Impl& p = *impl_;
  const std::size_t k = m.label.size();
  const std::size_t l = m.NumSupportVectors();
  p.dim = m.dim;
  p.num_classes = m.num_classes;
  p.mean = m.mean;
  p.scale = m.scale;
  p.nodes.resize(l * (m.dim + 1));
  p.sv.resize(l);
  for (std::size_t s = 0; s < l; ++s) {
    p.sv[s] = p.nodes.data() + s * (m.dim + 1);
    WriteNodes(std::span<const double>(m.support_vectors.data() + s * m.dim, m.dim), p.sv[s]);
  }
  p.sv_coef = m.sv_coef;
  p.coef_rows.resize(k > 0 ? k - 1 : 0);
  for (std::size_t r = 0; r < p.coef_rows.size(); ++r) p.coef_rows[r] = p.sv_coef.data() + r * l;
  p.rho = m.rho;
  p.prob_a = m.prob_a;
  p.prob_b = m.prob_b;
  p.label.assign(m.label.begin(), m.label.end());
  p.n_sv.assign(m.n_sv.begin(), m.n_sv.end());

  svm_model& s = p.model;
  s.param.svm_type = C_SVC;
  s.param.kernel_type = RBF;
  s.param.degree = 3;
  s.param.gamma = m.kernel_gamma;
  s.nr_class = static_cast<int>(k);
  s.l = static_cast<int>(l);
  s.SV = p.sv.empty() ? nullptr : p.sv.data();
  s.sv_coef = p.coef_rows.empty() ? nullptr : p.coef_rows.data();
  s.rho = p.rho.empty() ? nullptr : p.rho.data();
  s.probA = p.prob_a.empty() ? nullptr : p.prob_a.data();
  s.probB = p.prob_b.empty() ? nullptr : p.prob_b.data();
  s.sv_indices = nullptr;
  s.label = p.label.data();
  s.nSV = p.n_sv.data();
  s.free_sv = 0;
}

void SvmPredictor::DecisionValues(std::span<const double> x, std::span<double> out) const {
  const Impl& p = *impl_;
  if (p.label.size() < 2) return;
  const auto q = p.Query(x);
  svm_predict_values(&p.model, q.data(), out.data());
}

std::int32_t SvmPredictor::Vote(std::span<const double> x) const {
  const Impl& p = *impl_;
  if (p.label.size() < 2) return p.label[0];
  const auto q = p.Query(x);
  std::vector<double> dec(p.rho.size());
  return static_cast<std::int32_t>(svm_predict_values(&p.model, q.data(), dec.data()));
}

std::int32_t SvmPredictor::PredictProba(std::span<const double> x, std::span<double> out) const {
  const Impl& p = *impl_;
  std::fill(out.begin(), out.begin() + static_cast<std::ptrdiff_t>(p.num_classes), 0.0);
  if (p.label.size() < 2 || p.prob_a.empty()) {
    const std::int32_t label = Vote(x);
    out[static_cast<std::size_t>(label)] = 1.0;
    return label;
  }
  const auto q = p.Query(x);
  std::vector<double> prob(p.label.size());
  svm_predict_probability(&p.model, q.data(), prob.data());
  for (std::size_t c = 0; c < prob.size(); ++c) out[static_cast<std::size_t>(p.label[c])] = prob[c];
  // The label is the argmax of what was written (ties to the smallest class), not libsvm's vote.
  std::size_t best = 0;
  for (std::size_t c = 1; c < p.num_classes; ++c) {
    if (out[c] > out[best]) best = c;
  }
  return static_cast<std::int32_t>(best);
}

}  // namespace underfoot::models::train
