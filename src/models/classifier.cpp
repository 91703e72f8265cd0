#include "underfoot/models/train/classifier.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <array>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <utility>

#include "underfoot/models/train/fit_input.hpp"

namespace underfoot::models::train {
namespace {

using nlohmann::json;

// ---- Typed access to payload fields; every failure names the model type and the field.

[[noreturn]] void Bad(std::string_view type, const std::string& message) {
  throw std::invalid_argument(fmt::format("{} payload: {}", type, message));
}

const json& Field(const json& j, std::string_view type, const char* name) {
  if (!j.is_object()) Bad(type, fmt::format("expected a JSON object holding '{}'", name));
  const auto it = j.find(name);
  if (it == j.end()) Bad(type, fmt::format("field '{}' is missing", name));
  return *it;
}

std::uint64_t GetUnsigned(const json& j, std::string_view type, const char* name) {
  const json& v = Field(j, type, name);
  if (!v.is_number_integer() || (v.is_number_integer() && !v.is_number_unsigned() && v.get<std::int64_t>() < 0)) {
    Bad(type, fmt::format("field '{}' must be a non-negative integer, found {}", name, v.dump()));
  }
  return v.get<std::uint64_t>();
}

std::size_t GetSize(const json& j, std::string_view type, const char* name) {
  return static_cast<std::size_t>(GetUnsigned(j, type, name));
}

// The bounds of every count a classifier payload gives that sizes an allocation not backed by an
// array of the payload itself (classifier.hpp: kMaxClassifierDim, kMaxClassifierClasses,
// kMaxMlpLayerUnits). Counts that are array lengths are backed by the payload (already in memory);
// with these bounds no product of counts overflows.
std::size_t GetDim(const json& j, std::string_view type) {
  const std::size_t dim = GetSize(j, type, "dim");
  if (dim == 0 || dim > kMaxClassifierDim)
    Bad(type, fmt::format("field 'dim' = {} must be in 1..{}", dim, kMaxClassifierDim));
  return dim;
}

std::size_t GetNumClasses(const json& j, std::string_view type) {
  const std::size_t k = GetSize(j, type, "num_classes");
  if (k == 0 || k > kMaxClassifierClasses) {
    Bad(type, fmt::format("field 'num_classes' = {} must be in 1..{}", k, kMaxClassifierClasses));
  }
  return k;
}

double GetDouble(const json& j, std::string_view type, const char* name) {
  const json& v = Field(j, type, name);
  if (!v.is_number()) Bad(type, fmt::format("field '{}' must be a number, found {}", name, v.dump()));
  // A file cannot hold a non-finite number (JSON writes it as null): refused here too, so that what
  // SaveClassifier checks in memory is what the loader reads back.
  const double x = v.get<double>();
  if (!std::isfinite(x)) Bad(type, fmt::format("field '{}' = {} is not a finite number", name, x));
  return x;
}

bool GetBool(const json& j, std::string_view type, const char* name) {
  const json& v = Field(j, type, name);
  if (!v.is_boolean()) Bad(type, fmt::format("field '{}' must be true or false, found {}", name, v.dump()));
  return v.get<bool>();
}

constexpr std::size_t kAnySize = std::numeric_limits<std::size_t>::max();

const json& GetArray(const json& j, std::string_view type, const char* name, std::size_t expected) {
  const json& v = Field(j, type, name);
  if (!v.is_array()) Bad(type, fmt::format("field '{}' must be an array", name));
  if (expected != kAnySize && v.size() != expected) {
    Bad(type, fmt::format("field '{}' has {} elements, expected {}", name, v.size(), expected));
  }
  return v;
}

std::vector<double> GetDoubles(const json& j, std::string_view type, const char* name, std::size_t expected) {
  const json& a = GetArray(j, type, name, expected);
  std::vector<double> out;
  out.reserve(a.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (!a[i].is_number()) Bad(type, fmt::format("{}[{}] must be a number, found {}", name, i, a[i].dump()));
    const double v = a[i].get<double>();
    if (!std::isfinite(v)) Bad(type, fmt::format("{}[{}] is not finite", name, i));
    out.push_back(v);
  }
  return out;
}

template <class Int>
std::vector<Int> GetInts(const json& j, std::string_view type, const char* name, std::size_t expected) {
  const json& a = GetArray(j, type, name, expected);
  std::vector<Int> out;
  out.reserve(a.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    const json& v = a[i];
    bool ok = v.is_number_integer();
    if (ok) {
      if (v.is_number_unsigned()) {
        ok = v.get<std::uint64_t>() <= static_cast<std::uint64_t>(std::numeric_limits<Int>::max());
      } else {
        const auto s = v.get<std::int64_t>();
        ok = s >= static_cast<std::int64_t>(std::numeric_limits<Int>::min()) &&
             s <= static_cast<std::int64_t>(std::numeric_limits<Int>::max());
      }
    }
    if (!ok)
      Bad(type, fmt::format("{}[{}] must be an integer in {}..{}, found {}", name, i, std::numeric_limits<Int>::min(),
                            std::numeric_limits<Int>::max(), v.dump()));
    out.push_back(v.get<Int>());
  }
  return out;
}

void CheckType(const json& j, std::string_view type) {
  const json& t = Field(j, type, "type");
  if (!t.is_string() || t.get<std::string>() != type)
    Bad(type, fmt::format("field 'type' is {}, expected \"{}\"", t.dump(), type));
}

// The node arrays of a forest payload (random_forest, decision_tree), every index checked.
RandomForestModel ParseForestNodes(const json& j, std::string_view kType, std::size_t num_trees) {
  RandomForestModel m;
  m.dim = GetDim(j, kType);
  m.num_classes = GetNumClasses(j, kType);
  m.tree_roots = GetInts<std::uint32_t>(j, kType, "tree_roots", kAnySize);
  const auto feature = GetInts<std::int32_t>(j, kType, "feature", kAnySize);
  const std::size_t n = feature.size();
  const auto threshold = GetDoubles(j, kType, "threshold", n);
  const auto left = GetInts<std::int32_t>(j, kType, "left", n);
  const auto right = GetInts<std::int32_t>(j, kType, "right", n);
  const auto value = GetInts<std::int32_t>(j, kType, "value", n);
  m.feature_importances = GetDoubles(j, kType, "feature_importances", m.dim);
  if (m.tree_roots.empty()) Bad(kType, "field 'tree_roots' is empty (no trees)");
  if (m.tree_roots.size() != num_trees) {
    Bad(kType,
        fmt::format("field 'tree_roots' has {} trees, params.num_trees says {}", m.tree_roots.size(), num_trees));
  }
  if (m.tree_roots[0] != 0) Bad(kType, fmt::format("tree_roots[0] = {} must be 0", m.tree_roots[0]));
  m.nodes.resize(n);
  for (std::size_t t = 0; t < m.tree_roots.size(); ++t) {
    const std::size_t begin = m.tree_roots[t];
    const std::size_t end = t + 1 < m.tree_roots.size() ? m.tree_roots[t + 1] : n;
    if (end <= begin || end > n) {
      Bad(kType, fmt::format("tree_roots[{}] = {}: tree roots must increase and stay below the {} nodes",
                             t + 1 < m.tree_roots.size() ? t + 1 : t,
                             t + 1 < m.tree_roots.size() ? m.tree_roots[t + 1] : m.tree_roots[t], n));
    }
    for (std::size_t i = begin; i < end; ++i) {
      if (value[i] < 0 || static_cast<std::size_t>(value[i]) >= m.num_classes) {
        Bad(kType, fmt::format("value[{}] = {} is not a class in 0..{}", i, value[i], m.num_classes - 1));
      }
      if (feature[i] < 0) {
        if (feature[i] != kForestLeaf || left[i] != -1 || right[i] != -1) {
          Bad(kType, fmt::format("node {}: a leaf must have feature, left and right = -1 (found {}, {}, {})", i,
                                 feature[i], left[i], right[i]));
        }
      } else {
        if (static_cast<std::size_t>(feature[i]) >= m.dim) {
          Bad(kType, fmt::format("feature[{}] = {} is not a feature in 0..{}", i, feature[i], m.dim - 1));
        }
        for (const auto& [name, child] : {std::pair{"left", left[i]}, std::pair{"right", right[i]}}) {
          if (child <= static_cast<std::int64_t>(i) || static_cast<std::size_t>(child) >= end) {
            Bad(kType,
                fmt::format("{}[{}] = {}: a child must come after its parent and inside its tree {} (nodes {}..{})",
                            name, i, child, t, begin, end - 1));
          }
        }
      }
      m.nodes[i] = ForestNode{threshold[i], feature[i], left[i], right[i], value[i]};
    }
  }
  if (!ValidateForest(m.View()).has_value()) Bad(kType, ValidateForest(m.View()).error().message);
  return m;
}

// The parameters of each model as its payload's "params" object (and ModelSpecParams).
json ParamsJson(const RandomForestParams& p) {
  return json{{"num_trees", p.num_trees},
              {"max_depth", p.max_depth},
              {"min_samples_split", p.min_samples_split},
              {"min_samples_leaf", p.min_samples_leaf},
              {"max_features", p.max_features},
              {"bootstrap", p.bootstrap},
              {"seed", p.seed},
              {"threads", p.threads},
              {"max_bins", p.max_bins}};
}
json ParamsJson(const GaussianNbParams& p) { return json{{"var_smoothing", p.var_smoothing}}; }
json ParamsJson(const KnnParams& p) { return json{{"k", p.k}, {"standardize", p.standardize}}; }
json ParamsJson(const SvmParams& p) {
  return json{{"C", p.C},
              {"gamma", p.gamma},
              {"standardize", p.standardize},
              {"probability", p.probability},
              {"cache_mb", p.cache_mb},
              {"tolerance", p.tolerance},
              {"seed", p.seed}};
}
json ParamsJson(const MlpParams& p) {
  return json{{"hidden", p.hidden},
              {"dropout", p.dropout},
              {"learning_rate", p.learning_rate},
              {"beta1", p.beta1},
              {"beta2", p.beta2},
              {"epsilon", p.epsilon},
              {"alpha", p.alpha},
              {"batch_size", p.batch_size},
              {"epochs", p.epochs},
              {"standardize", p.standardize},
              {"seed", p.seed}};
}
json ParamsJson(const LogisticRegressionParams& p) {
  return json{{"C", p.C}, {"tolerance", p.tolerance}, {"max_iter", p.max_iter}, {"standardize", p.standardize}};
}
json ParamsJson(const DecisionTreeParams& p) {
  return json{{"max_depth", p.max_depth},
              {"min_samples_split", p.min_samples_split},
              {"min_samples_leaf", p.min_samples_leaf},
              {"max_bins", p.max_bins},
              {"seed", p.seed}};
}
json ParamsJson(const XgboostParams& p) {
  return json{{"num_rounds", p.num_rounds},  {"max_depth", p.max_depth}, {"eta", p.eta},
              {"subsample", p.subsample},    {"colsample", p.colsample}, {"min_child_weight", p.min_child_weight},
              {"lambda", p.lambda},          {"seed", p.seed},           {"nthread", p.nthread},
              {"tree_method", p.tree_method}};
}

}  // namespace

// ---- Classifier

std::int32_t Classifier::Predict(std::span<const double> x) const {
  const std::size_t k = NumClasses();
  if (k <= 64) {
    std::array<double, 64> out{};
    return PredictProba(x, std::span<double>(out.data(), k));
  }
  std::vector<double> out(k);
  return PredictProba(x, out);
}

void Classifier::CheckQuery(std::string_view where, std::span<const double> x, std::span<double> out) const {
  if (Dim() == 0) throw std::logic_error(fmt::format("{}: the model is not fitted", where));
  if (x.size() != Dim())
    throw std::invalid_argument(fmt::format("{}: x has {} values, the model has dim {}", where, x.size(), Dim()));
  if (out.size() < NumClasses()) {
    throw std::invalid_argument(fmt::format("{}: out has room for {} probabilities, the model has {} classes", where,
                                            out.size(), NumClasses()));
  }
}

// ---- Random forest

void RandomForestClassifier::Fit(std::span<const double> X_row_major, std::size_t rows, std::size_t dim,
                                 std::span<const std::int32_t> y, std::size_t num_classes) {
  model_ = TrainRandomForest(X_row_major, rows, dim, y, num_classes, params_, progress_);
}

std::int32_t RandomForestClassifier::PredictProba(std::span<const double> x, std::span<double> out) const {
  CheckQuery("RandomForestClassifier::PredictProba", x, out);
  return ForestPredictProba(model_.View(), x, out);
}

json RandomForestClassifier::ToJson() const {
  json feature = json::array(), threshold = json::array(), left = json::array(), right = json::array(),
       value = json::array();
  for (const ForestNode& n : model_.nodes) {
    feature.push_back(n.feature);
    threshold.push_back(n.threshold);
    left.push_back(n.left);
    right.push_back(n.right);
    value.push_back(n.value);
  }
  return json{{"type", "random_forest"},
              {"dim", model_.dim},
              {"num_classes", model_.num_classes},
              {"params", ParamsJson(params_)},
              {"tree_roots", model_.tree_roots},
              {"feature", std::move(feature)},
              {"threshold", std::move(threshold)},
              {"left", std::move(left)},
              {"right", std::move(right)},
              {"value", std::move(value)},
              {"feature_importances", model_.feature_importances}};
}

std::unique_ptr<RandomForestClassifier> RandomForestClassifier::FromJson(const json& j) {
  constexpr std::string_view kType = "random_forest";
  CheckType(j, kType);
  const json& p = Field(j, kType, "params");
  RandomForestParams params;
  params.num_trees = GetSize(p, kType, "num_trees");
  params.max_depth = GetSize(p, kType, "max_depth");
  params.min_samples_split = GetSize(p, kType, "min_samples_split");
  params.min_samples_leaf = GetSize(p, kType, "min_samples_leaf");
  params.max_features = GetSize(p, kType, "max_features");
  params.bootstrap = GetBool(p, kType, "bootstrap");
  params.seed = GetUnsigned(p, kType, "seed");
  params.threads = GetSize(p, kType, "threads");
  params.max_bins = GetSize(p, kType, "max_bins");

  RandomForestModel m = ParseForestNodes(j, kType, params.num_trees);
  auto c = std::make_unique<RandomForestClassifier>(params);
  c->model_ = std::move(m);
  return c;
}

// ---- Gaussian naive Bayes

void GaussianNbClassifier::Fit(std::span<const double> X_row_major, std::size_t rows, std::size_t dim,
                               std::span<const std::int32_t> y, std::size_t num_classes) {
  model_ = TrainGaussianNb(X_row_major, rows, dim, y, num_classes, params_);
  if (progress_) progress_(1, 1);
}

std::int32_t GaussianNbClassifier::PredictProba(std::span<const double> x, std::span<double> out) const {
  CheckQuery("GaussianNbClassifier::PredictProba", x, out);
  return GaussianNbPredictProba(model_.View(), x, out);
}

json GaussianNbClassifier::ToJson() const {
  return json{{"type", "gaussian_nb"},
              {"dim", model_.dim},
              {"num_classes", model_.num_classes()},
              {"params", ParamsJson(params_)},
              {"prior", model_.prior},
              {"mean", model_.mean},
              {"var", model_.var}};
}

std::unique_ptr<GaussianNbClassifier> GaussianNbClassifier::FromJson(const json& j) {
  constexpr std::string_view kType = "gaussian_nb";
  CheckType(j, kType);
  GaussianNbParams params;
  params.var_smoothing = GetDouble(Field(j, kType, "params"), kType, "var_smoothing");
  GaussianNbModel m;
  m.dim = GetDim(j, kType);
  const std::size_t k = GetNumClasses(j, kType);
  m.prior = GetDoubles(j, kType, "prior", k);
  m.mean = GetDoubles(j, kType, "mean", k * m.dim);
  m.var = GetDoubles(j, kType, "var", k * m.dim);
  double total = 0.0;
  for (std::size_t c = 0; c < k; ++c) {
    if (!(m.prior[c] >= 0.0 && m.prior[c] <= 1.0))
      Bad(kType, fmt::format("prior[{}] = {} is not in [0, 1]", c, m.prior[c]));
    total += m.prior[c];
  }
  if (!(std::abs(total - 1.0) <= 1e-9)) Bad(kType, fmt::format("the priors sum to {}, not 1", total));
  for (std::size_t i = 0; i < m.var.size(); ++i) {
    if (!(m.var[i] > 0.0)) Bad(kType, fmt::format("var[{}] = {} must be > 0", i, m.var[i]));
  }
  auto c = std::make_unique<GaussianNbClassifier>(params);
  c->model_ = std::move(m);
  return c;
}

// ---- kNN

void KnnClassifier::Fit(std::span<const double> X_row_major, std::size_t rows, std::size_t dim,
                        std::span<const std::int32_t> y, std::size_t num_classes) {
  constexpr std::string_view kWhere = "KnnClassifier::Fit";
  ValidateFitInput(kWhere, X_row_major, rows, dim, y, num_classes);
  if (params_.k < 1 || params_.k > kMaxK || params_.k > rows) {
    throw std::invalid_argument(
        fmt::format("{}: k = {} must be in 1..min(kMaxK = {}, rows = {})", kWhere, params_.k, kMaxK, rows));
  }
  if (num_classes > kMaxClasses) {
    throw std::invalid_argument(
        fmt::format("{}: num_classes = {} exceeds kMaxClasses = {}", kWhere, num_classes, kMaxClasses));
  }
  std::vector<double> mean, scale;
  if (params_.standardize) {
    mean.assign(dim, 0.0);
    scale.assign(dim, 1.0);
    for (std::size_t j = 0; j < dim; ++j) ColumnStandardisation(X_row_major, rows, dim, j, mean[j], scale[j]);
  }
  LabelledSet set(dim, num_classes);
  std::vector<double> z(dim);
  for (std::size_t i = 0; i < rows; ++i) {
    for (std::size_t j = 0; j < dim; ++j) {
      const double v = X_row_major[i * dim + j];
      z[j] = params_.standardize ? (v - mean[j]) / scale[j] : v;
    }
    set.Add(z, y[i]);
  }
  set_ = std::move(set);
  mean_ = std::move(mean);
  scale_ = std::move(scale);
  if (progress_) progress_(1, 1);
}

std::int32_t KnnClassifier::PredictProba(std::span<const double> x, std::span<double> out) const {
  CheckQuery("KnnClassifier::PredictProba", x, out);
  if (!params_.standardize) return KnnPredictProba(set_.View(), params_.k, x, out);
  const std::size_t dim = set_.dim();
  std::array<double, 256> small{};
  std::vector<double> large;
  double* z = small.data();
  if (dim > small.size()) {
    large.resize(dim);
    z = large.data();
  }
  for (std::size_t j = 0; j < dim; ++j) z[j] = (x[j] - mean_[j]) / scale_[j];
  return KnnPredictProba(set_.View(), params_.k, std::span<const double>(z, dim), out);
}

json KnnClassifier::ToJson() const {
  return json{
      {"type", "knn"}, {"dim", set_.dim()}, {"num_classes", set_.num_classes()}, {"params", ParamsJson(params_)},
      {"mean", mean_}, {"scale", scale_},   {"features", set_.features()},       {"labels", set_.labels()}};
}

std::unique_ptr<KnnClassifier> KnnClassifier::FromJson(const json& j) {
  constexpr std::string_view kType = "knn";
  CheckType(j, kType);
  const json& p = Field(j, kType, "params");
  KnnParams params;
  params.k = GetSize(p, kType, "k");
  params.standardize = GetBool(p, kType, "standardize");
  const std::size_t dim = GetDim(j, kType);
  const std::size_t k = GetSize(j, kType, "num_classes");
  if (k == 0 || k > kMaxClasses) Bad(kType, fmt::format("field 'num_classes' = {} must be in 1..{}", k, kMaxClasses));
  const auto labels = GetInts<std::int32_t>(j, kType, "labels", kAnySize);
  const std::size_t rows = labels.size();
  if (rows == 0) Bad(kType, "field 'labels' is empty (no training rows)");
  if (params.k < 1 || params.k > kMaxK || params.k > rows) {
    Bad(kType, fmt::format("params.k = {} must be in 1..min({}, rows = {})", params.k, kMaxK, rows));
  }
  const auto features = GetDoubles(j, kType, "features", rows * dim);
  auto c = std::make_unique<KnnClassifier>(params);
  c->mean_ = GetDoubles(j, kType, "mean", params.standardize ? dim : 0);
  c->scale_ = GetDoubles(j, kType, "scale", params.standardize ? dim : 0);
  for (std::size_t i = 0; i < c->scale_.size(); ++i) {
    if (!(c->scale_[i] > 0.0)) Bad(kType, fmt::format("scale[{}] = {} must be > 0", i, c->scale_[i]));
  }
  LabelledSet set(dim, k);
  for (std::size_t r = 0; r < rows; ++r) {
    if (labels[r] < 0 || static_cast<std::size_t>(labels[r]) >= k) {
      Bad(kType, fmt::format("labels[{}] = {} is not a class in 0..{}", r, labels[r], k - 1));
    }
    set.Add(std::span<const double>(features.data() + r * dim, dim), labels[r]);
  }
  c->set_ = std::move(set);
  return c;
}

// ---- RBF SVM (libsvm)

void SvmClassifier::Fit(std::span<const double> X_row_major, std::size_t rows, std::size_t dim,
                        std::span<const std::int32_t> y, std::size_t num_classes) {
  SvmModel m = TrainSvm(X_row_major, rows, dim, y, num_classes, params_);
  SvmPredictor predictor(m);
  model_ = std::move(m);
  predictor_ = std::move(predictor);
  if (progress_) progress_(1, 1);
}

std::int32_t SvmClassifier::PredictProba(std::span<const double> x, std::span<double> out) const {
  CheckQuery("SvmClassifier::PredictProba", x, out);
  return predictor_.PredictProba(x, out);
}

void SvmClassifier::DecisionValues(std::span<const double> x, std::span<double> out) const {
  constexpr std::string_view kWhere = "SvmClassifier::DecisionValues";
  if (Dim() == 0) throw std::logic_error(fmt::format("{}: the model is not fitted", kWhere));
  if (x.size() != Dim())
    throw std::invalid_argument(fmt::format("{}: x has {} values, the model has dim {}", kWhere, x.size(), Dim()));
  if (out.size() < NumPairs()) {
    throw std::invalid_argument(
        fmt::format("{}: out has room for {} values, the model has {} pairs", kWhere, out.size(), NumPairs()));
  }
  predictor_.DecisionValues(x, out);
}

std::int32_t SvmClassifier::VotePredict(std::span<const double> x) const {
  constexpr std::string_view kWhere = "SvmClassifier::VotePredict";
  if (Dim() == 0) throw std::logic_error(fmt::format("{}: the model is not fitted", kWhere));
  if (x.size() != Dim())
    throw std::invalid_argument(fmt::format("{}: x has {} values, the model has dim {}", kWhere, x.size(), Dim()));
  return predictor_.Vote(x);
}

json SvmClassifier::ToJson() const {
  return json{{"type", "svm"},
              {"dim", model_.dim},
              {"num_classes", model_.num_classes},
              {"params", ParamsJson(params_)},
              {"kernel_gamma", model_.kernel_gamma},
              {"mean", model_.mean},
              {"scale", model_.scale},
              {"label", model_.label},
              {"n_sv", model_.n_sv},
              {"support_vectors", model_.support_vectors},
              {"sv_coef", model_.sv_coef},
              {"rho", model_.rho},
              {"prob_a", model_.prob_a},
              {"prob_b", model_.prob_b}};
}

std::unique_ptr<SvmClassifier> SvmClassifier::FromJson(const json& j) {
  constexpr std::string_view kType = "svm";
  CheckType(j, kType);
  const json& p = Field(j, kType, "params");
  SvmParams params;
  params.C = GetDouble(p, kType, "C");
  params.gamma = GetDouble(p, kType, "gamma");
  params.standardize = GetBool(p, kType, "standardize");
  params.probability = GetBool(p, kType, "probability");
  params.cache_mb = GetDouble(p, kType, "cache_mb");
  params.tolerance = GetDouble(p, kType, "tolerance");
  params.seed = GetUnsigned(p, kType, "seed");
  try {
    ValidateSvmParams("field 'params'", params);
  } catch (const std::invalid_argument& e) {
    Bad(kType, e.what());
  }

  constexpr auto kIntMax = static_cast<std::size_t>(std::numeric_limits<int>::max());
  SvmModel m;
  m.dim = GetDim(j, kType);
  m.num_classes = GetNumClasses(j, kType);
  m.kernel_gamma = GetDouble(j, kType, "kernel_gamma");
  if (!(m.kernel_gamma > 0.0) || !std::isfinite(m.kernel_gamma))
    Bad(kType, fmt::format("field 'kernel_gamma' = {} must be > 0", m.kernel_gamma));
  if (params.gamma > 0.0 && m.kernel_gamma != params.gamma) {
    Bad(kType, fmt::format("field 'kernel_gamma' = {} differs from params.gamma = {}", m.kernel_gamma, params.gamma));
  }
  m.mean = GetDoubles(j, kType, "mean", params.standardize ? m.dim : 0);
  m.scale = GetDoubles(j, kType, "scale", params.standardize ? m.dim : 0);
  for (std::size_t i = 0; i < m.scale.size(); ++i) {
    if (!(m.scale[i] > 0.0)) Bad(kType, fmt::format("scale[{}] = {} must be > 0", i, m.scale[i]));
  }
  m.label = GetInts<std::int32_t>(j, kType, "label", kAnySize);
  const std::size_t k = m.label.size();
  if (k == 0 || k > m.num_classes)
    Bad(kType, fmt::format("field 'label' has {} classes, expected 1..num_classes = {}", k, m.num_classes));
  for (std::size_t c = 0; c < k; ++c) {
    if (m.label[c] < 0 || static_cast<std::size_t>(m.label[c]) >= m.num_classes) {
      Bad(kType, fmt::format("label[{}] = {} is not a class in 0..{}", c, m.label[c], m.num_classes - 1));
    }
    if (c > 0 && m.label[c] <= m.label[c - 1]) {
      Bad(kType, fmt::format("label[{}] = {}: the trained classes must increase (label[{}] = {})", c, m.label[c], c - 1,
                             m.label[c - 1]));
    }
  }
  m.n_sv = GetInts<std::int32_t>(j, kType, "n_sv", k);
  std::size_t l = 0;
  for (std::size_t c = 0; c < k; ++c) {
    // Every class of a pair has a support vector (y^T a = 0 with a != 0), so every trained class has one.
    const std::int32_t least = k >= 2 ? 1 : 0;
    if (m.n_sv[c] < least || (k == 1 && m.n_sv[c] != 0)) {
      Bad(kType, fmt::format("n_sv[{}] = {} must be {}", c, m.n_sv[c],
                             k == 1 ? "0 (a model of one class has no support vectors)" : ">= 1"));
    }
    l += static_cast<std::size_t>(m.n_sv[c]);
  }
  if (l > kIntMax) Bad(kType, fmt::format("field 'n_sv' sums to {} support vectors, more than {}", l, kIntMax));
  const std::size_t pairs = m.NumPairs();
  m.support_vectors = GetDoubles(j, kType, "support_vectors", l * m.dim);
  m.sv_coef = GetDoubles(j, kType, "sv_coef", (k - 1) * l);
  for (std::size_t i = 0; i < m.sv_coef.size(); ++i) {
    // The solver clips every a_t to [0, C], and sv_coef = y_t a_t.
    if (std::abs(m.sv_coef[i]) > params.C)
      Bad(kType, fmt::format("sv_coef[{}] = {} exceeds C = {} in magnitude", i, m.sv_coef[i], params.C));
  }
  m.rho = GetDoubles(j, kType, "rho", pairs);
  m.prob_a = GetDoubles(j, kType, "prob_a", params.probability ? pairs : 0);
  m.prob_b = GetDoubles(j, kType, "prob_b", params.probability ? pairs : 0);
  auto c = std::make_unique<SvmClassifier>(params);
  c->predictor_ = SvmPredictor(m);
  c->model_ = std::move(m);
  return c;
}

// ---- Shared by the models that keep only the classes with training rows

namespace {

// "classes": ascending class indices in 0..num_classes-1, at least one.
std::vector<std::int32_t> GetTrainedClasses(const json& j, std::string_view type, std::size_t num_classes) {
  auto classes = GetInts<std::int32_t>(j, type, "classes", kAnySize);
  if (classes.empty() || classes.size() > num_classes) {
    Bad(type, fmt::format("field 'classes' has {} classes, expected 1..num_classes = {}", classes.size(), num_classes));
  }
  for (std::size_t c = 0; c < classes.size(); ++c) {
    if (classes[c] < 0 || static_cast<std::size_t>(classes[c]) >= num_classes) {
      Bad(type, fmt::format("classes[{}] = {} is not a class in 0..{}", c, classes[c], num_classes - 1));
    }
    if (c > 0 && classes[c] <= classes[c - 1]) {
      Bad(type, fmt::format("classes[{}] = {}: the trained classes must increase (classes[{}] = {})", c, classes[c],
                            c - 1, classes[c - 1]));
    }
  }
  return classes;
}

void GetStandardisation(const json& j, std::string_view type, bool standardize, std::size_t dim,
                        std::vector<double>& mean, std::vector<double>& scale) {
  mean = GetDoubles(j, type, "mean", standardize ? dim : 0);
  scale = GetDoubles(j, type, "scale", standardize ? dim : 0);
  for (std::size_t i = 0; i < scale.size(); ++i) {
    if (!(scale[i] > 0.0)) Bad(type, fmt::format("scale[{}] = {} must be > 0", i, scale[i]));
  }
}

std::string GetString(const json& j, std::string_view type, const char* name) {
  const json& v = Field(j, type, name);
  if (!v.is_string()) Bad(type, fmt::format("field '{}' must be a string", name));
  return v.get<std::string>();
}

template <class F>
void ParamsCheck(std::string_view type, F&& validate) {
  try {
    validate();
  } catch (const std::invalid_argument& e) {
    Bad(type, e.what());
  }
}

}  // namespace

// ---- MLP

void MlpClassifier::Fit(std::span<const double> X_row_major, std::size_t rows, std::size_t dim,
                        std::span<const std::int32_t> y, std::size_t num_classes) {
  model_ = TrainMlp(X_row_major, rows, dim, y, num_classes, params_, progress_);
}

std::int32_t MlpClassifier::PredictProba(std::span<const double> x, std::span<double> out) const {
  CheckQuery("MlpClassifier::PredictProba", x, out);
  return MlpPredictProba(model_, x, out);
}

json MlpClassifier::ToJson() const {
  json weights = json::array(), biases = json::array();
  for (std::size_t l = 0; l < model_.net.NumLayers(); ++l) {
    weights.push_back(model_.net.weights[l]);
    biases.push_back(model_.net.biases[l]);
  }
  return json{{"type", "mlp"},
              {"dim", model_.dim},
              {"num_classes", model_.num_classes},
              {"params", ParamsJson(params_)},
              {"mean", model_.mean},
              {"scale", model_.scale},
              {"classes", model_.classes},
              {"sizes", model_.net.sizes},
              {"weights", std::move(weights)},
              {"biases", std::move(biases)},
              {"final_loss", model_.final_loss}};
}

std::unique_ptr<MlpClassifier> MlpClassifier::FromJson(const json& j) {
  constexpr std::string_view kType = "mlp";
  CheckType(j, kType);
  const json& p = Field(j, kType, "params");
  MlpParams params;
  const auto hidden = GetInts<std::uint32_t>(p, kType, "hidden", kAnySize);
  params.hidden.assign(hidden.begin(), hidden.end());
  params.dropout = GetDouble(p, kType, "dropout");
  params.learning_rate = GetDouble(p, kType, "learning_rate");
  params.beta1 = GetDouble(p, kType, "beta1");
  params.beta2 = GetDouble(p, kType, "beta2");
  params.epsilon = GetDouble(p, kType, "epsilon");
  params.alpha = GetDouble(p, kType, "alpha");
  params.batch_size = GetSize(p, kType, "batch_size");
  params.epochs = GetSize(p, kType, "epochs");
  params.standardize = GetBool(p, kType, "standardize");
  params.seed = GetUnsigned(p, kType, "seed");
  ParamsCheck(kType, [&] { ValidateMlpParams("field 'params'", params); });
  MlpModel m;
  m.dim = GetDim(j, kType);
  m.num_classes = GetNumClasses(j, kType);
  GetStandardisation(j, kType, params.standardize, m.dim, m.mean, m.scale);
  m.classes = GetTrainedClasses(j, kType, m.num_classes);
  m.final_loss = GetDouble(j, kType, "final_loss");
  const auto sizes = GetInts<std::uint32_t>(j, kType, "sizes", m.classes.size() == 1 ? 0 : params.hidden.size() + 2);
  if (m.classes.size() > 1) {
    std::vector<std::size_t> expected{m.dim};
    expected.insert(expected.end(), params.hidden.begin(), params.hidden.end());
    expected.push_back(m.classes.size());
    for (std::size_t l = 0; l < sizes.size(); ++l) {
      if (sizes[l] != expected[l])
        Bad(kType, fmt::format("sizes[{}] = {}, expected {} (dim, params.hidden, classes)", l, sizes[l], expected[l]));
    }
    m.net.sizes = expected;
  }
  // Each layer's arrays are checked against its sizes before they are copied (GetDoubles compares
  // the array's length first), so a size the payload does not back is refused, never allocated.
  const std::size_t layers = m.net.sizes.empty() ? 0 : m.net.sizes.size() - 1;
  const json& weights = GetArray(j, kType, "weights", layers);
  const json& biases = GetArray(j, kType, "biases", layers);
  for (std::size_t l = 0; l < layers; ++l) {
    const std::string wname = fmt::format("weights[{}]", l), bname = fmt::format("biases[{}]", l);
    const json wrap{{wname, weights[l]}, {bname, biases[l]}};
    m.net.weights.push_back(GetDoubles(wrap, kType, wname.c_str(), m.net.sizes[l] * m.net.sizes[l + 1]));
    m.net.biases.push_back(GetDoubles(wrap, kType, bname.c_str(), m.net.sizes[l + 1]));
  }
  auto c = std::make_unique<MlpClassifier>(params);
  c->model_ = std::move(m);
  return c;
}

// ---- Logistic regression

void LogisticRegressionClassifier::Fit(std::span<const double> X_row_major, std::size_t rows, std::size_t dim,
                                       std::span<const std::int32_t> y, std::size_t num_classes) {
  model_ = TrainLogisticRegression(X_row_major, rows, dim, y, num_classes, params_);
  if (progress_) progress_(1, 1);
}

std::int32_t LogisticRegressionClassifier::PredictProba(std::span<const double> x, std::span<double> out) const {
  CheckQuery("LogisticRegressionClassifier::PredictProba", x, out);
  return LogisticRegressionPredictProba(model_, x, out);
}

json LogisticRegressionClassifier::ToJson() const {
  return json{{"type", "logistic_regression"},
              {"dim", model_.dim},
              {"num_classes", model_.num_classes},
              {"params", ParamsJson(params_)},
              {"mean", model_.mean},
              {"scale", model_.scale},
              {"classes", model_.classes},
              {"coef", model_.coef},
              {"intercept", model_.intercept},
              {"iterations", model_.iterations},
              {"gradient_max", model_.gradient_max}};
}

std::unique_ptr<LogisticRegressionClassifier> LogisticRegressionClassifier::FromJson(const json& j) {
  constexpr std::string_view kType = "logistic_regression";
  CheckType(j, kType);
  const json& p = Field(j, kType, "params");
  LogisticRegressionParams params;
  params.C = GetDouble(p, kType, "C");
  params.tolerance = GetDouble(p, kType, "tolerance");
  params.max_iter = GetSize(p, kType, "max_iter");
  params.standardize = GetBool(p, kType, "standardize");
  ParamsCheck(kType, [&] { ValidateLogisticRegressionParams("field 'params'", params); });
  LogisticRegressionModel m;
  m.dim = GetDim(j, kType);
  m.num_classes = GetNumClasses(j, kType);
  GetStandardisation(j, kType, params.standardize, m.dim, m.mean, m.scale);
  m.classes = GetTrainedClasses(j, kType, m.num_classes);
  const std::size_t k = m.classes.size() == 1 ? 0 : m.classes.size();
  m.coef = GetDoubles(j, kType, "coef", k * m.dim);
  m.intercept = GetDoubles(j, kType, "intercept", k);
  m.iterations = GetSize(j, kType, "iterations");
  m.gradient_max = GetDouble(j, kType, "gradient_max");
  auto c = std::make_unique<LogisticRegressionClassifier>(params);
  c->model_ = std::move(m);
  return c;
}

// ---- Decision tree

void DecisionTreeClassifier::Fit(std::span<const double> X_row_major, std::size_t rows, std::size_t dim,
                                 std::span<const std::int32_t> y, std::size_t num_classes) {
  model_ = TrainDecisionTree(X_row_major, rows, dim, y, num_classes, params_);
  if (progress_) progress_(1, 1);
}

std::int32_t DecisionTreeClassifier::PredictProba(std::span<const double> x, std::span<double> out) const {
  CheckQuery("DecisionTreeClassifier::PredictProba", x, out);
  return DecisionTreePredictProba(model_, x, out);
}

json DecisionTreeClassifier::ToJson() const {
  json feature = json::array(), threshold = json::array(), left = json::array(), right = json::array(),
       value = json::array();
  for (const ForestNode& n : model_.tree.nodes) {
    feature.push_back(n.feature);
    threshold.push_back(n.threshold);
    left.push_back(n.left);
    right.push_back(n.right);
    value.push_back(n.value);
  }
  return json{{"type", "decision_tree"},
              {"dim", model_.tree.dim},
              {"num_classes", model_.tree.num_classes},
              {"params", ParamsJson(params_)},
              {"tree_roots", model_.tree.tree_roots},
              {"feature", std::move(feature)},
              {"threshold", std::move(threshold)},
              {"left", std::move(left)},
              {"right", std::move(right)},
              {"value", std::move(value)},
              {"feature_importances", model_.tree.feature_importances},
              {"leaf_proba", model_.leaf_proba}};
}

std::unique_ptr<DecisionTreeClassifier> DecisionTreeClassifier::FromJson(const json& j) {
  constexpr std::string_view kType = "decision_tree";
  CheckType(j, kType);
  const json& p = Field(j, kType, "params");
  DecisionTreeParams params;
  params.max_depth = GetSize(p, kType, "max_depth");
  params.min_samples_split = GetSize(p, kType, "min_samples_split");
  params.min_samples_leaf = GetSize(p, kType, "min_samples_leaf");
  params.max_bins = GetSize(p, kType, "max_bins");
  params.seed = GetUnsigned(p, kType, "seed");
  DecisionTreeModel m;
  m.tree = ParseForestNodes(j, kType, 1);
  const std::size_t k = m.tree.num_classes;
  m.leaf_proba = GetDoubles(j, kType, "leaf_proba", m.tree.nodes.size() * k);
  for (std::size_t i = 0; i < m.tree.nodes.size(); ++i) {
    if (!m.tree.nodes[i].IsLeaf()) continue;
    double sum = 0.0;
    std::size_t best = 0;
    for (std::size_t c = 0; c < k; ++c) {
      const double v = m.leaf_proba[i * k + c];
      if (!(v >= 0.0 && v <= 1.0)) Bad(kType, fmt::format("leaf_proba[{}] = {} is not in [0, 1]", i * k + c, v));
      sum += v;
      if (v > m.leaf_proba[i * k + best]) best = c;
    }
    if (!(std::abs(sum - 1.0) <= 1e-9)) Bad(kType, fmt::format("leaf_proba of node {} sums to {}, not 1", i, sum));
    if (static_cast<std::int32_t>(best) != m.tree.nodes[i].value) {
      Bad(kType, fmt::format("leaf_proba of node {}: its largest class {} is not the leaf's value[{}] = {}", i, best, i,
                             m.tree.nodes[i].value));
    }
  }
  auto c = std::make_unique<DecisionTreeClassifier>(params);
  c->model_ = std::move(m);
  return c;
}

// ---- XGBoost

void XgboostClassifier::Fit(std::span<const double> X_row_major, std::size_t rows, std::size_t dim,
                            std::span<const std::int32_t> y, std::size_t num_classes) {
  model_ = TrainXgboost(X_row_major, rows, dim, y, num_classes, params_, progress_);
}

std::int32_t XgboostClassifier::PredictProba(std::span<const double> x, std::span<double> out) const {
  CheckQuery("XgboostClassifier::PredictProba", x, out);
  return XgboostPredictProba(model_, x, out);
}

json XgboostClassifier::ToJson() const {
  return json{{"type", "xgboost"},
              {"dim", model_.dim},
              {"num_classes", model_.num_classes},
              {"params", ParamsJson(params_)},
              {"classes", model_.classes},
              {"booster_format", "ubj"},
              {"booster", Base64Encode(model_.ubj)}};
}

std::unique_ptr<XgboostClassifier> XgboostClassifier::FromJson(const json& j) {
  constexpr std::string_view kType = "xgboost";
  CheckType(j, kType);
  const json& p = Field(j, kType, "params");
  XgboostParams params;
  params.num_rounds = GetSize(p, kType, "num_rounds");
  params.max_depth = GetSize(p, kType, "max_depth");
  params.eta = GetDouble(p, kType, "eta");
  params.subsample = GetDouble(p, kType, "subsample");
  params.colsample = GetDouble(p, kType, "colsample");
  params.min_child_weight = GetDouble(p, kType, "min_child_weight");
  params.lambda = GetDouble(p, kType, "lambda");
  params.seed = GetUnsigned(p, kType, "seed");
  params.nthread = GetSize(p, kType, "nthread");
  params.tree_method = GetString(p, kType, "tree_method");
  ParamsCheck(kType, [&] { ValidateXgboostParams("field 'params'", params); });
  XgboostModel m;
  m.dim = GetDim(j, kType);
  m.num_classes = GetNumClasses(j, kType);
  m.classes = GetTrainedClasses(j, kType, m.num_classes);
  const std::string format = GetString(j, kType, "booster_format");
  if (format != "ubj") Bad(kType, fmt::format("field 'booster_format' = \"{}\", expected \"ubj\"", format));
  const std::string text = GetString(j, kType, "booster");
  if (m.classes.size() == 1) {
    if (!text.empty()) Bad(kType, "field 'booster' must be empty for a model of one trained class");
  } else {
    try {
      m.ubj = Base64Decode(text);
      m.booster = XgboostBooster::Load(m.ubj, m.classes.size());
    } catch (const std::exception& e) {
      Bad(kType, fmt::format("field 'booster' is not a valid xgboost model: {}", e.what()));
    }
    if (m.booster.NumFeatures() != m.dim) {
      Bad(kType, fmt::format("field 'booster' has {} features, field 'dim' says {}", m.booster.NumFeatures(), m.dim));
    }
    if (m.booster.BoostedRounds() != params.num_rounds) {
      Bad(kType, fmt::format("field 'booster' has {} rounds, params.num_rounds says {}", m.booster.BoostedRounds(),
                             params.num_rounds));
    }
  }
  auto c = std::make_unique<XgboostClassifier>(params);
  c->model_ = std::move(m);
  return c;
}

// ---- Factory, serialisation

nlohmann::json ModelSpecParams(const ModelSpec& spec) {
  return std::visit([](const auto& p) { return ParamsJson(p); }, spec);
}

std::unique_ptr<Classifier> MakeClassifier(const ModelSpec& spec) {
  return std::visit(
      [](const auto& params) -> std::unique_ptr<Classifier> {
        using P = std::decay_t<decltype(params)>;
        if constexpr (std::is_same_v<P, RandomForestParams>) {
          return std::make_unique<RandomForestClassifier>(params);
        } else if constexpr (std::is_same_v<P, GaussianNbParams>) {
          return std::make_unique<GaussianNbClassifier>(params);
        } else if constexpr (std::is_same_v<P, KnnParams>) {
          return std::make_unique<KnnClassifier>(params);
        } else if constexpr (std::is_same_v<P, SvmParams>) {
          return std::make_unique<SvmClassifier>(params);
        } else if constexpr (std::is_same_v<P, MlpParams>) {
          return std::make_unique<MlpClassifier>(params);
        } else if constexpr (std::is_same_v<P, LogisticRegressionParams>) {
          return std::make_unique<LogisticRegressionClassifier>(params);
        } else if constexpr (std::is_same_v<P, DecisionTreeParams>) {
          return std::make_unique<DecisionTreeClassifier>(params);
        } else {
          static_assert(std::is_same_v<P, XgboostParams>, "a ModelSpec alternative without a classifier");
          return std::make_unique<XgboostClassifier>(params);
        }
      },
      spec);
}

namespace {

template <std::size_t... I>
ModelSpec DefaultSpecAt(std::size_t i, std::index_sequence<I...> /*alternatives*/) {
  ModelSpec spec;
  ((i == I ? static_cast<void>(spec.emplace<I>()) : static_cast<void>(0)), ...);
  return spec;
}

}  // namespace

std::optional<ModelSpec> DefaultModelSpec(std::string_view kind) {
  for (std::size_t i = 0; i < kClassifierKinds.size(); ++i) {
    if (kClassifierKinds[i] == kind)
      return DefaultSpecAt(i, std::make_index_sequence<std::variant_size_v<ModelSpec>>{});
  }
  return std::nullopt;
}

std::unique_ptr<Classifier> ClassifierFromJson(const json& payload) {
  const json& type = Field(payload, "classifier", "type");
  if (!type.is_string()) Bad("classifier", fmt::format("field 'type' must be a string, found {}", type.dump()));
  const auto t = type.get<std::string>();
  if (t == "random_forest") return RandomForestClassifier::FromJson(payload);
  if (t == "gaussian_nb") return GaussianNbClassifier::FromJson(payload);
  if (t == "knn") return KnnClassifier::FromJson(payload);
  if (t == "svm") return SvmClassifier::FromJson(payload);
  if (t == "mlp") return MlpClassifier::FromJson(payload);
  if (t == "logistic_regression") return LogisticRegressionClassifier::FromJson(payload);
  if (t == "decision_tree") return DecisionTreeClassifier::FromJson(payload);
  if (t == "xgboost") return XgboostClassifier::FromJson(payload);
  Bad("classifier", fmt::format("field 'type' = \"{}\" is not one of {}", t, fmt::join(kClassifierKinds, ", ")));
}

}  // namespace underfoot::models::train
