#include "underfoot/models/train/classifier.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <string>
#include <tuple>
#include <type_traits>
#include <utility>

#include "underfoot/models/descriptor_fusion.hpp"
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

std::size_t GetNumClasses(const json& j, std::string_view type, std::size_t max_classes) {
  const std::size_t k = GetSize(j, type, "num_classes");
  if (k == 0 || k > max_classes) Bad(type, fmt::format("field 'num_classes' = {} must be in 1..{}", k, max_classes));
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

std::string GetString(const json& j, std::string_view type, const char* name) {
  const json& v = Field(j, type, name);
  if (!v.is_string()) Bad(type, fmt::format("field '{}' must be a string", name));
  return v.get<std::string>();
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

template <class F>
void ParamsCheck(std::string_view type, F&& validate) {
  try {
    validate();
  } catch (const std::invalid_argument& e) {
    Bad(type, e.what());
  }
}

// ---- Parameters: declared once per model
//
// A model's parameters, with the range a recipe may set and one line of doc, are one Describe
// function (config_visitor.hpp). The same declaration reads a recipe's [model] table (pipelines),
// writes a payload's "params" object (ParamsWriter) and reads it back in the same order
// (ParamsReader, which then runs the trainer's own check where the model has one). A model file
// is checked by type only: its values were the trainer's, whatever range a recipe allows.

constexpr std::uint64_t kBig = 1000000;

void Describe(RandomForestParams& p, ConfigVisitor& v) {
  v.Count("num_trees", p.num_trees, 1, 100000, "trees of the forest");
  v.Count("max_depth", p.max_depth, 0, 1000, "largest tree depth (root = 0); 0 = unlimited");
  v.Count("min_samples_split", p.min_samples_split, 2, kBig, "a node with fewer rows is a leaf");
  v.Count("min_samples_leaf", p.min_samples_leaf, 1, kBig, "rows each child of a split keeps at least");
  v.Count("max_features", p.max_features, 0, 100000, "features tried per split; 0 = floor(sqrt(dim))");
  v.Flag("bootstrap", p.bootstrap, "grow each tree on a bootstrap sample of the rows");
  v.Seed("seed", p.seed, "seeds the bootstrap and the features tried");
  v.Count("threads", p.threads, 0, 256, "worker threads; 0 = one per core");
  v.Count("max_bins", p.max_bins, 0, 65536, "quantile bins per feature (2..65536); 0 = exact splits");
}
void Describe(GaussianNbParams& p, ConfigVisitor& v) {
  v.Real("var_smoothing", p.var_smoothing, 0.0, 1.0, "share of the largest variance added to every variance");
}
void Describe(KnnParams& p, ConfigVisitor& v) {
  v.Count("k", p.k, 1, 1000, "neighbours that vote");
  v.Flag("standardize", p.standardize, "z-score the features with the training mean and deviation");
  v.Choice("precision", p.precision, kKnnPrecisions,
           "the rows and distances in double, or float32 (half the exported flash; the export answers as the host)");
  v.Choice("references", p.references, kKnnReferences,
           "keep every training row, or one mean pattern per class (the foot-force method's references)");
}
void Describe(KnnVoteParams& p, ConfigVisitor& v) {
  static constexpr std::array<std::string_view, 3> kVoteBy = {"descriptor", "channel", "given"};
  v.Count("k", p.k, 1, 1000, "neighbours that vote in each group's kNN");
  v.Flag("standardize", p.standardize, "z-score the features with the training mean and deviation");
  v.Choice("vote_by", p.vote_by, kVoteBy,
           "one kNN per descriptor or statistic, per channel, or per group as `groups` gives them");
  v.Counts("groups", p.groups, 0, kMaxVoteGroups - 1,
           "vote_by = \"given\": the group of each feature column (a recipe fills it otherwise)");
  v.Seed("seed", p.seed, "seeds the choice among classes the fusion rule leaves tied");
  v.Choice("precision", p.precision, kKnnPrecisions,
           "the rows and distances in double, or float32 (half the exported flash; the export answers as the host)");
  v.Choice("references", p.references, kKnnReferences,
           "keep every training row, or one mean pattern per class (the foot-force method's references)");
}
void Describe(SvmParams& p, ConfigVisitor& v) {
  v.Positive("C", p.C, 1e12, "penalty of the C-SVC");
  v.Real("gamma", p.gamma, 0.0, 1e12, "RBF width; 0 = scikit-learn's gamma='scale'");
  v.Flag("standardize", p.standardize, "z-score the features with the training mean and deviation");
  v.Flag("probability", p.probability, "Platt sigmoids and pairwise coupling; false: the vote's one-hot");
  v.Positive("cache_mb", p.cache_mb, 1e6, "libsvm's kernel cache in MB");
  v.Positive("tolerance", p.tolerance, 1.0, "stopping tolerance of libsvm's solver");
  v.Seed("seed", p.seed, "seeds libsvm's probability cross-validation");
}
void Describe(MlpParams& p, ConfigVisitor& v) {
  v.Counts("hidden", p.hidden, 1, kMaxMlpLayerUnits, "units of each hidden layer (ReLU), in order");
  v.Real("dropout", p.dropout, 0.0, 0.95, "dropout probability of every hidden unit in training");
  v.Positive("learning_rate", p.learning_rate, 10.0, "Adam's step size");
  v.Real("beta1", p.beta1, 0.0, 0.999999, "Adam's first-moment decay");
  v.Real("beta2", p.beta2, 0.0, 0.999999, "Adam's second-moment decay");
  v.Positive("epsilon", p.epsilon, 1.0, "Adam's epsilon");
  v.Real("alpha", p.alpha, 0.0, 1e6, "L2 penalty (scikit-learn's alpha)");
  v.Count("batch_size", p.batch_size, 1, kBig, "rows per minibatch");
  v.Count("epochs", p.epochs, 1, 100000, "passes over the training rows");
  v.Flag("standardize", p.standardize, "z-score the features with the training mean and deviation");
  v.Seed("seed", p.seed, "seeds the initialisation, the shuffles and the dropout masks");
}
void Describe(LogisticRegressionParams& p, ConfigVisitor& v) {
  v.Positive("C", p.C, 1e12, "inverse L2 penalty (scikit-learn's C)");
  v.Positive("tolerance", p.tolerance, 1.0, "stopping tolerance on the gradient");
  v.Count("max_iter", p.max_iter, 1, 10000000, "largest number of L-BFGS iterations");
  v.Flag("standardize", p.standardize, "z-score the features with the training mean and deviation");
}
void Describe(DecisionTreeParams& p, ConfigVisitor& v) {
  v.Count("max_depth", p.max_depth, 0, 1000, "largest tree depth (root = 0); 0 = unlimited");
  v.Count("min_samples_split", p.min_samples_split, 2, kBig, "a node with fewer rows is a leaf");
  v.Count("min_samples_leaf", p.min_samples_leaf, 1, kBig, "rows each child of a split keeps at least");
  v.Count("max_bins", p.max_bins, 0, 65536, "quantile bins per feature (2..65536); 0 = exact splits");
  v.Seed("seed", p.seed, "seeds the tie-breaks");
}
constexpr std::array<std::string_view, 3> kTreeMethods = {"hist", "approx", "exact"};
void Describe(XgboostParams& p, ConfigVisitor& v) {
  v.Count("num_rounds", p.num_rounds, 1, 100000, "boosting rounds");
  v.Count("max_depth", p.max_depth, 1, 64, "largest tree depth");
  v.Positive("eta", p.eta, 1.0, "shrinkage");
  v.Positive("subsample", p.subsample, 1.0, "row subsampling per tree");
  v.Positive("colsample", p.colsample, 1.0, "feature subsampling per tree (colsample_bytree)");
  v.Real("min_child_weight", p.min_child_weight, 0.0, 1e12, "smallest hessian sum in a child");
  v.Real("lambda", p.lambda, 0.0, 1e12, "L2 penalty on leaf weights");
  v.Seed("seed", p.seed, "xgboost's seed (subsampling)");
  v.Count("nthread", p.nthread, 1, 1024, "xgboost's OpenMP threads");
  v.Choice("tree_method", p.tree_method, kTreeMethods, "xgboost's tree_method");
}

// The trainer's own check of the parameters, run on load too (none for the other models).
template <class P>
void CheckParams(const char* /*where*/, const P& /*params*/) {}
void CheckParams(const char* where, const SvmParams& p) { ValidateSvmParams(where, p); }
void CheckParams(const char* where, const MlpParams& p) { ValidateMlpParams(where, p); }
void CheckParams(const char* where, const LogisticRegressionParams& p) { ValidateLogisticRegressionParams(where, p); }
void CheckParams(const char* where, const XgboostParams& p) { ValidateXgboostParams(where, p); }

/// Writes each declared parameter into a JSON object.
class ParamsWriter final : public ConfigVisitor {
 public:
  json j = json::object();
  void Table(std::string_view /*name*/, std::string_view /*doc*/) override {}
  void Count(std::string_view key, std::size_t& v, std::size_t, std::size_t, std::string_view) override { Put(key, v); }
  void Integer(std::string_view key, int& v, int, int, std::string_view) override { Put(key, v); }
  void Seed(std::string_view key, std::uint64_t& v, std::string_view) override { Put(key, v); }
  void Real(std::string_view key, double& v, double, double, std::string_view) override { Put(key, v); }
  void Positive(std::string_view key, double& v, double, std::string_view) override { Put(key, v); }
  void Flag(std::string_view key, bool& v, std::string_view) override { Put(key, v); }
  void Choice(std::string_view key, std::string& v, std::span<const std::string_view>, std::string_view) override {
    Put(key, v);
  }
  void Choices(std::string_view key, std::vector<std::string>& v, std::span<const std::string_view>, bool,
               std::string_view) override {
    Put(key, v);
  }
  void Reals(std::string_view key, std::vector<double>& v, double, double, std::string_view) override { Put(key, v); }
  void Integers(std::string_view key, std::vector<int>& v, int, int, std::string_view) override { Put(key, v); }
  void Counts(std::string_view key, std::vector<std::size_t>& v, std::size_t, std::size_t, std::string_view) override {
    Put(key, v);
  }

 private:
  template <class T>
  void Put(std::string_view key, const T& v) {
    j[std::string(key)] = v;
  }
};

/// Reads each declared parameter from a payload's "params" object, by type, naming the field.
class ParamsReader final : public ConfigVisitor {
 public:
  ParamsReader(const json& j, std::string_view type) : j_(j), type_(type) {}
  void Table(std::string_view /*name*/, std::string_view /*doc*/) override {}
  void Count(std::string_view key, std::size_t& v, std::size_t, std::size_t, std::string_view) override {
    v = GetSize(j_, type_, Name(key));
  }
  void Integer(std::string_view key, int& v, int, int, std::string_view) override {
    const json& x = Field(j_, type_, Name(key));
    if (!x.is_number_integer() || x.get<std::int64_t>() < std::numeric_limits<int>::min() ||
        x.get<std::int64_t>() > std::numeric_limits<int>::max())
      Bad(type_, fmt::format("field '{}' must be an integer, found {}", key, x.dump()));
    v = static_cast<int>(x.get<std::int64_t>());
  }
  void Seed(std::string_view key, std::uint64_t& v, std::string_view) override {
    v = GetUnsigned(j_, type_, Name(key));
  }
  void Real(std::string_view key, double& v, double, double, std::string_view) override {
    v = GetDouble(j_, type_, Name(key));
  }
  void Positive(std::string_view key, double& v, double, std::string_view) override {
    v = GetDouble(j_, type_, Name(key));
  }
  void Flag(std::string_view key, bool& v, std::string_view) override { v = GetBool(j_, type_, Name(key)); }
  void Choice(std::string_view key, std::string& v, std::span<const std::string_view> choices,
              std::string_view) override {
    v = GetString(j_, type_, Name(key));
    if (std::find(choices.begin(), choices.end(), v) == choices.end())
      Bad(type_, fmt::format("field '{}' = \"{}\" is not one of {}", key, v, fmt::join(choices, ", ")));
  }
  void Choices(std::string_view key, std::vector<std::string>& v, std::span<const std::string_view>, bool,
               std::string_view) override {
    const json& a = GetArray(j_, type_, Name(key), kAnySize);
    v.clear();
    for (const auto& x : a) {
      if (!x.is_string()) Bad(type_, fmt::format("field '{}' must hold strings", key));
      v.push_back(x.get<std::string>());
    }
  }
  void Reals(std::string_view key, std::vector<double>& v, double, double, std::string_view) override {
    v = GetDoubles(j_, type_, Name(key), kAnySize);
  }
  void Integers(std::string_view key, std::vector<int>& v, int, int, std::string_view) override {
    v = GetInts<int>(j_, type_, Name(key), kAnySize);
  }
  void Counts(std::string_view key, std::vector<std::size_t>& v, std::size_t, std::size_t, std::string_view) override {
    const auto units = GetInts<std::uint32_t>(j_, type_, Name(key), kAnySize);  // each < 2^32
    v.assign(units.begin(), units.end());
  }

 private:
  const char* Name(std::string_view key) {
    name_ = std::string(key);
    return name_.c_str();
  }
  const json& j_;
  std::string_view type_;
  std::string name_;
};

template <class P>
json ParamsJson(const P& params) {
  P copy = params;
  ParamsWriter w;
  Describe(copy, w);
  return std::move(w.j);
}

template <class P>
void ReadParams(const json& payload, std::string_view type, P& params) {
  ParamsReader r(Field(payload, type, "params"), type);
  Describe(params, r);
  ParamsCheck(type, [&] { CheckParams("field 'params'", params); });
}

// ---- Payloads: the fields of each model, stated once
//
// A model's payload is one function template, PayloadFields(io, model, params), that goes through
// its fields in the order the loader reads and checks them. PayloadWriter runs it to write the
// payload (ToJson), PayloadReader to read it back (FromJson), so the two cannot drift apart; the
// checks only a loaded payload needs stand under `if constexpr (Io::kReads)`.

// What a PayloadFields function gets: the model and parameters to write (const), or to fill.
template <class Io, class T>
using Data = std::conditional_t<Io::kReads, T, const T>;

class PayloadWriter {
 public:
  static constexpr bool kReads = false;

  explicit PayloadWriter(std::string_view type) { j_["type"] = std::string(type); }
  [[nodiscard]] json Take() && { return std::move(j_); }

  // A field (the length the reader expects of an array is not written).
  template <class T>
  void Field(const char* name, T&& value, std::size_t /*length*/ = kAnySize) {
    j_[name] = std::forward<T>(value);
  }
  template <class P>
  void Params(const P& params) {
    j_["params"] = ParamsJson(params);
  }
  void Shape(std::size_t dim, std::size_t num_classes, std::size_t /*max_classes*/ = kMaxClassifierClasses) {
    j_["dim"] = dim;
    j_["num_classes"] = num_classes;
  }
  void Standardisation(const std::vector<double>& mean, const std::vector<double>& scale, bool /*standardize*/,
                       std::size_t /*dim*/) {
    j_["mean"] = mean;
    j_["scale"] = scale;
  }
  void Classes(const std::vector<std::int32_t>& classes, std::size_t /*num_classes*/) { j_["classes"] = classes; }
  void Constant(const char* name, const char* value) { j_[name] = value; }

 private:
  json j_;
};

class PayloadReader {
 public:
  static constexpr bool kReads = true;

  PayloadReader(const json& payload, std::string_view type) : j_(payload), type_(type) { CheckType(j_, type_); }
  [[nodiscard]] const json& payload() const { return j_; }
  [[nodiscard]] std::string_view type() const { return type_; }
  [[noreturn]] void Fail(const std::string& message) const { Bad(type_, message); }

  void Field(const char* name, double& value) const { value = GetDouble(j_, type_, name); }
  void Field(const char* name, std::size_t& value) const { value = GetSize(j_, type_, name); }
  // An array of `length` values (kAnySize: any length).
  template <class T>
  void Field(const char* name, std::vector<T>& values, std::size_t length) const {
    if constexpr (std::is_same_v<T, double>) {
      values = GetDoubles(j_, type_, name, length);
    } else {
      values = GetInts<T>(j_, type_, name, length);
    }
  }
  template <class P>
  void Params(P& params) const {
    ReadParams(j_, type_, params);
  }
  // "dim" in 1..kMaxClassifierDim and "num_classes" in 1..max_classes.
  void Shape(std::size_t& dim, std::size_t& num_classes, std::size_t max_classes = kMaxClassifierClasses) const {
    dim = GetDim(j_, type_);
    num_classes = GetNumClasses(j_, type_, max_classes);
  }
  // "mean" and "scale" (dim values each with standardisation, scales > 0, none without).
  void Standardisation(std::vector<double>& mean, std::vector<double>& scale, bool standardize, std::size_t dim) const {
    GetStandardisation(j_, type_, standardize, dim, mean, scale);
  }
  // "classes": the trained classes, ascending in 0..num_classes-1.
  void Classes(std::vector<std::int32_t>& classes, std::size_t num_classes) const {
    classes = GetTrainedClasses(j_, type_, num_classes);
  }
  // A string field that must be `value`.
  void Constant(const char* name, const char* value) const {
    const std::string found = GetString(j_, type_, name);
    if (found != value) Fail(fmt::format("field '{}' = \"{}\", expected \"{}\"", name, found, value));
  }

 private:
  const json& j_;
  std::string_view type_;
};

// Every payload starts with its type and parameters.
template <class Model, class P>
json WritePayload(std::string_view type, const Model& model, const P& params) {
  PayloadWriter io(type);
  io.Params(params);
  PayloadFields(io, model, params);
  return std::move(io).Take();
}

template <class Model, class P>
void ReadPayload(const json& payload, std::string_view type, Model& model, P& params) {
  PayloadReader io(payload, type);
  io.Params(params);
  PayloadFields(io, model, params);
}

// ---- The payload of each model

// The nodes of a forest payload (random_forest, decision_tree), one array per ForestNode member,
// with its shape; reading checks every index.
void ForestFields(PayloadWriter& io, const RandomForestModel& m, std::size_t /*num_trees*/) {
  json feature = json::array(), threshold = json::array(), left = json::array(), right = json::array(),
       value = json::array();
  for (const ForestNode& n : m.nodes) {
    feature.push_back(n.feature);
    threshold.push_back(n.threshold);
    left.push_back(n.left);
    right.push_back(n.right);
    value.push_back(n.value);
  }
  io.Shape(m.dim, m.num_classes);
  io.Field("tree_roots", m.tree_roots);
  io.Field("feature", std::move(feature));
  io.Field("threshold", std::move(threshold));
  io.Field("left", std::move(left));
  io.Field("right", std::move(right));
  io.Field("value", std::move(value));
  io.Field("feature_importances", m.feature_importances);
}

void ForestFields(PayloadReader& io, RandomForestModel& m, std::size_t num_trees) {
  const json& j = io.payload();
  const std::string_view type = io.type();
  io.Shape(m.dim, m.num_classes);
  m.tree_roots = GetInts<std::uint32_t>(j, type, "tree_roots", kAnySize);
  const auto feature = GetInts<std::int32_t>(j, type, "feature", kAnySize);
  const std::size_t n = feature.size();
  const auto threshold = GetDoubles(j, type, "threshold", n);
  const auto left = GetInts<std::int32_t>(j, type, "left", n);
  const auto right = GetInts<std::int32_t>(j, type, "right", n);
  const auto value = GetInts<std::int32_t>(j, type, "value", n);
  m.feature_importances = GetDoubles(j, type, "feature_importances", m.dim);
  if (m.tree_roots.empty()) Bad(type, "field 'tree_roots' is empty (no trees)");
  if (m.tree_roots.size() != num_trees) {
    Bad(type, fmt::format("field 'tree_roots' has {} trees, params.num_trees says {}", m.tree_roots.size(), num_trees));
  }
  if (m.tree_roots[0] != 0) Bad(type, fmt::format("tree_roots[0] = {} must be 0", m.tree_roots[0]));
  m.nodes.resize(n);
  for (std::size_t t = 0; t < m.tree_roots.size(); ++t) {
    const std::size_t begin = m.tree_roots[t];
    const std::size_t end = t + 1 < m.tree_roots.size() ? m.tree_roots[t + 1] : n;
    if (end <= begin || end > n) {
      Bad(type, fmt::format("tree_roots[{}] = {}: tree roots must increase and stay below the {} nodes",
                            t + 1 < m.tree_roots.size() ? t + 1 : t,
                            t + 1 < m.tree_roots.size() ? m.tree_roots[t + 1] : m.tree_roots[t], n));
    }
    for (std::size_t i = begin; i < end; ++i) {
      if (value[i] < 0 || static_cast<std::size_t>(value[i]) >= m.num_classes) {
        Bad(type, fmt::format("value[{}] = {} is not a class in 0..{}", i, value[i], m.num_classes - 1));
      }
      if (feature[i] < 0) {
        if (feature[i] != kForestLeaf || left[i] != -1 || right[i] != -1) {
          Bad(type, fmt::format("node {}: a leaf must have feature, left and right = -1 (found {}, {}, {})", i,
                                feature[i], left[i], right[i]));
        }
      } else {
        if (static_cast<std::size_t>(feature[i]) >= m.dim) {
          Bad(type, fmt::format("feature[{}] = {} is not a feature in 0..{}", i, feature[i], m.dim - 1));
        }
        for (const auto& [name, child] : {std::pair{"left", left[i]}, std::pair{"right", right[i]}}) {
          if (child <= static_cast<std::int64_t>(i) || static_cast<std::size_t>(child) >= end) {
            Bad(type,
                fmt::format("{}[{}] = {}: a child must come after its parent and inside its tree {} (nodes {}..{})",
                            name, i, child, t, begin, end - 1));
          }
        }
      }
      m.nodes[i] = ForestNode{threshold[i], feature[i], left[i], right[i], value[i]};
    }
  }
  if (!ValidateForest(m.View()).has_value()) Bad(type, ValidateForest(m.View()).error().message);
}

template <class Io>
void PayloadFields(Io& io, Data<Io, RandomForestModel>& m, Data<Io, RandomForestParams>& p) {
  ForestFields(io, m, p.num_trees);
}

template <class Io>
void PayloadFields(Io& io, Data<Io, GaussianNbModel>& m, Data<Io, GaussianNbParams>& /*params*/) {
  Data<Io, std::size_t> k = m.num_classes();  // prior.size(): a loaded payload gives it before prior
  io.Shape(m.dim, k);
  io.Field("prior", m.prior, k);
  io.Field("mean", m.mean, k * m.dim);
  io.Field("var", m.var, k * m.dim);
  if constexpr (Io::kReads) {
    double total = 0.0;
    for (std::size_t c = 0; c < k; ++c) {
      if (!(m.prior[c] >= 0.0 && m.prior[c] <= 1.0))
        io.Fail(fmt::format("prior[{}] = {} is not in [0, 1]", c, m.prior[c]));
      total += m.prior[c];
    }
    if (!(std::abs(total - 1.0) <= 1e-9)) io.Fail(fmt::format("the priors sum to {}, not 1", total));
    for (std::size_t i = 0; i < m.var.size(); ++i) {
      if (!(m.var[i] > 0.0)) io.Fail(fmt::format("var[{}] = {} must be > 0", i, m.var[i]));
    }
  }
}

// kNN keeps its training rows as a LabelledSet and its standardisation beside it: the payload's
// pieces are passed one by one (FromJson builds the set from them).
template <class Io, class P>
void KnnFields(Io& io, Data<Io, P>& p, Data<Io, std::size_t>& dim, Data<Io, std::size_t>& num_classes,
               Data<Io, std::vector<std::int32_t>>& labels, Data<Io, std::vector<double>>& features,
               Data<Io, std::vector<double>>& mean, Data<Io, std::vector<double>>& scale) {
  io.Params(p);
  io.Shape(dim, num_classes, kMaxClasses);
  io.Field("labels", labels, kAnySize);
  const std::size_t rows = labels.size();
  if constexpr (Io::kReads) {
    if (rows == 0) io.Fail("field 'labels' is empty (no training rows)");
    if (p.k < 1 || p.k > kMaxK || p.k > rows)
      io.Fail(fmt::format("params.k = {} must be in 1..min({}, rows = {})", p.k, kMaxK, rows));
  }
  io.Field("features", features, rows * dim);
  io.Standardisation(mean, scale, p.standardize, dim);
}

template <class Io>
void PayloadFields(Io& io, Data<Io, SvmModel>& m, Data<Io, SvmParams>& p) {
  io.Shape(m.dim, m.num_classes);
  io.Field("kernel_gamma", m.kernel_gamma);
  if constexpr (Io::kReads) {
    if (!(m.kernel_gamma > 0.0) || !std::isfinite(m.kernel_gamma))
      io.Fail(fmt::format("field 'kernel_gamma' = {} must be > 0", m.kernel_gamma));
    if (p.gamma > 0.0 && m.kernel_gamma != p.gamma) {
      io.Fail(fmt::format("field 'kernel_gamma' = {} differs from params.gamma = {}", m.kernel_gamma, p.gamma));
    }
  }
  io.Standardisation(m.mean, m.scale, p.standardize, m.dim);
  io.Field("label", m.label, kAnySize);
  const std::size_t k = m.label.size();
  if constexpr (Io::kReads) {
    if (k == 0 || k > m.num_classes)
      io.Fail(fmt::format("field 'label' has {} classes, expected 1..num_classes = {}", k, m.num_classes));
    for (std::size_t c = 0; c < k; ++c) {
      if (m.label[c] < 0 || static_cast<std::size_t>(m.label[c]) >= m.num_classes) {
        io.Fail(fmt::format("label[{}] = {} is not a class in 0..{}", c, m.label[c], m.num_classes - 1));
      }
      if (c > 0 && m.label[c] <= m.label[c - 1]) {
        io.Fail(fmt::format("label[{}] = {}: the trained classes must increase (label[{}] = {})", c, m.label[c], c - 1,
                            m.label[c - 1]));
      }
    }
  }
  io.Field("n_sv", m.n_sv, k);
  std::size_t l = 0;  // support vectors
  for (const std::int32_t n : m.n_sv) l += static_cast<std::size_t>(n);
  if constexpr (Io::kReads) {
    for (std::size_t c = 0; c < k; ++c) {
      // Every class of a pair has a support vector (y^T a = 0 with a != 0), so every trained class has one.
      const std::int32_t least = k >= 2 ? 1 : 0;
      if (m.n_sv[c] < least || (k == 1 && m.n_sv[c] != 0)) {
        io.Fail(fmt::format("n_sv[{}] = {} must be {}", c, m.n_sv[c],
                            k == 1 ? "0 (a model of one class has no support vectors)" : ">= 1"));
      }
    }
    constexpr auto kIntMax = static_cast<std::size_t>(std::numeric_limits<int>::max());
    if (l > kIntMax) io.Fail(fmt::format("field 'n_sv' sums to {} support vectors, more than {}", l, kIntMax));
  }
  const std::size_t pairs = m.NumPairs();
  io.Field("support_vectors", m.support_vectors, l * m.dim);
  io.Field("sv_coef", m.sv_coef, (k - 1) * l);
  if constexpr (Io::kReads) {
    for (std::size_t i = 0; i < m.sv_coef.size(); ++i) {
      // The solver clips every a_t to [0, C], and sv_coef = y_t a_t.
      if (std::abs(m.sv_coef[i]) > p.C)
        io.Fail(fmt::format("sv_coef[{}] = {} exceeds C = {} in magnitude", i, m.sv_coef[i], p.C));
    }
  }
  io.Field("rho", m.rho, pairs);
  io.Field("prob_a", m.prob_a, p.probability ? pairs : 0);
  io.Field("prob_b", m.prob_b, p.probability ? pairs : 0);
}

// The network of an MLP payload: "sizes" (dim, params.hidden, the trained classes; empty for one
// trained class), "weights" and "biases" (one array per layer).
void NetworkFields(PayloadWriter& io, const MlpModel& m, const MlpParams& /*params*/) {
  io.Field("sizes", m.net.sizes);
  io.Field("weights", m.net.weights);
  io.Field("biases", m.net.biases);
}

void NetworkFields(PayloadReader& io, MlpModel& m, const MlpParams& params) {
  const json& j = io.payload();
  const std::string_view type = io.type();
  const auto sizes = GetInts<std::uint32_t>(j, type, "sizes", m.classes.size() == 1 ? 0 : params.hidden.size() + 2);
  if (m.classes.size() > 1) {
    std::vector<std::size_t> expected{m.dim};
    expected.insert(expected.end(), params.hidden.begin(), params.hidden.end());
    expected.push_back(m.classes.size());
    for (std::size_t l = 0; l < sizes.size(); ++l) {
      if (sizes[l] != expected[l])
        Bad(type, fmt::format("sizes[{}] = {}, expected {} (dim, params.hidden, classes)", l, sizes[l], expected[l]));
    }
    m.net.sizes = expected;
  }
  // Each layer's arrays are checked against its sizes before they are copied (GetDoubles compares
  // the array's length first), so a size the payload does not back is refused, never allocated.
  const std::size_t layers = m.net.sizes.empty() ? 0 : m.net.sizes.size() - 1;
  const json& weights = GetArray(j, type, "weights", layers);
  const json& biases = GetArray(j, type, "biases", layers);
  for (std::size_t l = 0; l < layers; ++l) {
    const std::string wname = fmt::format("weights[{}]", l), bname = fmt::format("biases[{}]", l);
    const json wrap{{wname, weights[l]}, {bname, biases[l]}};
    m.net.weights.push_back(GetDoubles(wrap, type, wname.c_str(), m.net.sizes[l] * m.net.sizes[l + 1]));
    m.net.biases.push_back(GetDoubles(wrap, type, bname.c_str(), m.net.sizes[l + 1]));
  }
}

template <class Io>
void PayloadFields(Io& io, Data<Io, MlpModel>& m, Data<Io, MlpParams>& p) {
  io.Shape(m.dim, m.num_classes);
  io.Standardisation(m.mean, m.scale, p.standardize, m.dim);
  io.Classes(m.classes, m.num_classes);
  io.Field("final_loss", m.final_loss);
  NetworkFields(io, m, p);
}

template <class Io>
void PayloadFields(Io& io, Data<Io, LogisticRegressionModel>& m, Data<Io, LogisticRegressionParams>& p) {
  io.Shape(m.dim, m.num_classes);
  io.Standardisation(m.mean, m.scale, p.standardize, m.dim);
  io.Classes(m.classes, m.num_classes);
  const std::size_t k = m.classes.size() == 1 ? 0 : m.classes.size();  // rows of coef
  io.Field("coef", m.coef, k * m.dim);
  io.Field("intercept", m.intercept, k);
  io.Field("iterations", m.iterations);
  io.Field("gradient_max", m.gradient_max);
}

template <class Io>
void PayloadFields(Io& io, Data<Io, DecisionTreeModel>& m, Data<Io, DecisionTreeParams>& /*params*/) {
  ForestFields(io, m.tree, 1);
  const std::size_t k = m.tree.num_classes;
  io.Field("leaf_proba", m.leaf_proba, m.tree.nodes.size() * k);
  if constexpr (Io::kReads) {
    for (std::size_t i = 0; i < m.tree.nodes.size(); ++i) {
      if (!m.tree.nodes[i].IsLeaf()) continue;
      double sum = 0.0;
      std::size_t best = 0;
      for (std::size_t c = 0; c < k; ++c) {
        const double v = m.leaf_proba[i * k + c];
        if (!(v >= 0.0 && v <= 1.0)) io.Fail(fmt::format("leaf_proba[{}] = {} is not in [0, 1]", i * k + c, v));
        sum += v;
        if (v > m.leaf_proba[i * k + best]) best = c;
      }
      if (!(std::abs(sum - 1.0) <= 1e-9)) io.Fail(fmt::format("leaf_proba of node {} sums to {}, not 1", i, sum));
      if (static_cast<std::int32_t>(best) != m.tree.nodes[i].value) {
        io.Fail(fmt::format("leaf_proba of node {}: its largest class {} is not the leaf's value[{}] = {}", i, best, i,
                            m.tree.nodes[i].value));
      }
    }
  }
}

// The booster of an xgboost payload: its UBJSON bytes in base64 (empty for one trained class);
// reading loads it and checks it against the payload.
void BoosterField(PayloadWriter& io, const XgboostModel& m, const XgboostParams& /*params*/) {
  io.Field("booster", Base64Encode(m.ubj));
}

void BoosterField(PayloadReader& io, XgboostModel& m, const XgboostParams& params) {
  const std::string text = GetString(io.payload(), io.type(), "booster");
  if (m.classes.size() == 1) {
    if (!text.empty()) io.Fail("field 'booster' must be empty for a model of one trained class");
    return;
  }
  try {
    m.ubj = Base64Decode(text);
    m.booster = XgboostBooster::Load(m.ubj, m.classes.size());
  } catch (const std::exception& e) {
    io.Fail(fmt::format("field 'booster' is not a valid xgboost model: {}", e.what()));
  }
  if (m.booster.NumFeatures() != m.dim) {
    io.Fail(fmt::format("field 'booster' has {} features, field 'dim' says {}", m.booster.NumFeatures(), m.dim));
  }
  if (m.booster.BoostedRounds() != params.num_rounds) {
    io.Fail(fmt::format("field 'booster' has {} rounds, params.num_rounds says {}", m.booster.BoostedRounds(),
                        params.num_rounds));
  }
}

template <class Io>
void PayloadFields(Io& io, Data<Io, XgboostModel>& m, Data<Io, XgboostParams>& p) {
  io.Shape(m.dim, m.num_classes);
  io.Classes(m.classes, m.num_classes);
  io.Constant("booster_format", "ubj");
  BoosterField(io, m, p);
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
  fast_.reset();
  model_ = TrainRandomForest(X_row_major, rows, dim, y, num_classes, params_, progress_);
  BuildFast();
}

void RandomForestClassifier::BuildFast() {
  fast_.reset();
  try {
    fast_ = BuildFastForest(model_.View());
  } catch (const std::invalid_argument&) {
    // Outside the fast layout's bounds, or a threshold that is not a float32 value: the plain walk.
  }
}

std::int32_t RandomForestClassifier::PredictProba(std::span<const double> x, std::span<double> out) const {
  CheckQuery("RandomForestClassifier::PredictProba", x, out);
  if (fast_) return FastForestPredictProba(fast_->View(), x, out);
  return ForestPredictProba(model_.View(), x, out);
}

json RandomForestClassifier::ToJson() const { return WritePayload(Kind(), model_, params_); }

std::unique_ptr<RandomForestClassifier> RandomForestClassifier::FromJson(const json& j) {
  auto c = std::make_unique<RandomForestClassifier>();
  ReadPayload(j, c->Kind(), c->model_, c->params_);
  c->BuildFast();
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

json GaussianNbClassifier::ToJson() const { return WritePayload(Kind(), model_, params_); }

bool GaussianNbClassifier::AddClass(std::span<const double> X, std::size_t rows, std::size_t fitted_rows) {
  const std::size_t D = model_.dim;
  if (D == 0) throw std::logic_error("GaussianNbClassifier::AddClass: not fitted");
  if (X.size() != rows * D)
    throw std::invalid_argument("GaussianNbClassifier::AddClass: the rows do not match the model's features");
  if (rows == 0) {
    // A class without rows, as TrainGaussianNb makes one: prior 0, mean 0, variance 1, never predicted.
    model_.prior.push_back(0.0);
    model_.mean.insert(model_.mean.end(), D, 0.0);
    model_.var.insert(model_.var.end(), D, 1.0);
    return true;
  }
  std::vector<double> mean(D, 0.0), var(D, 0.0);
  for (std::size_t i = 0; i < rows; ++i) {
    for (std::size_t j = 0; j < D; ++j) {
      if (!std::isfinite(X[i * D + j]))
        throw std::invalid_argument(
            fmt::format("GaussianNbClassifier::AddClass: row {} feature {} is not finite", i, j));
      mean[j] += X[i * D + j];
    }
  }
  for (double& m : mean) m /= static_cast<double>(rows);
  double max_var = 0.0;
  for (std::size_t j = 0; j < D; ++j) {
    for (std::size_t i = 0; i < rows; ++i) {
      const double e = X[i * D + j] - mean[j];
      var[j] += e * e;
    }
    var[j] /= static_cast<double>(rows);
    max_var = std::max(max_var, var[j]);
  }
  const double epsilon = params_.var_smoothing * max_var;
  for (std::size_t j = 0; j < D; ++j) {
    var[j] += epsilon;
    if (!(var[j] > 0.0))
      throw std::invalid_argument(fmt::format(
          "GaussianNbClassifier::AddClass: feature {} is constant over the new class's rows and var_smoothing cannot "
          "make its variance positive",
          j));
  }
  const double n = static_cast<double>(fitted_rows), total = n + static_cast<double>(rows);
  for (double& p : model_.prior) p = p * n / total;
  model_.prior.push_back(static_cast<double>(rows) / total);
  model_.mean.insert(model_.mean.end(), mean.begin(), mean.end());
  model_.var.insert(model_.var.end(), var.begin(), var.end());
  return true;
}

bool GaussianNbClassifier::RemoveClass(std::size_t c, std::size_t fitted_rows) {
  const std::size_t D = model_.dim, C = model_.num_classes();
  (void)fitted_rows;  // the priors are shares: the others' renormalised are their counts' shares
  if (c >= C || C < 2) throw std::invalid_argument("GaussianNbClassifier::RemoveClass: no such class, or the last one");
  model_.prior.erase(model_.prior.begin() + static_cast<std::ptrdiff_t>(c));
  const auto first = static_cast<std::ptrdiff_t>(c * D), last = static_cast<std::ptrdiff_t>((c + 1) * D);
  model_.mean.erase(model_.mean.begin() + first, model_.mean.begin() + last);
  model_.var.erase(model_.var.begin() + first, model_.var.begin() + last);
  double sum = 0.0;
  for (const double p : model_.prior) sum += p;
  if (!(sum > 0.0)) throw std::invalid_argument("GaussianNbClassifier::RemoveClass: no class with rows would remain");
  for (double& p : model_.prior) p /= sum;
  return true;
}

std::unique_ptr<GaussianNbClassifier> GaussianNbClassifier::FromJson(const json& j) {
  auto c = std::make_unique<GaussianNbClassifier>();
  ReadPayload(j, c->Kind(), c->model_, c->params_);
  return c;
}

// ---- kNN

namespace {

// The rows of a kNN in precision "float": each value rounded once to float32 (the export writes
// these very values); empty for "double".
std::vector<float> KnnRowsF32(std::string_view precision, std::span<const double> rows) {
  if (precision != "float") return {};
  std::vector<float> f(rows.size());
  for (std::size_t i = 0; i < rows.size(); ++i) f[i] = static_cast<float>(rows[i]);
  return f;
}

// The references a kNN keeps of its (standardised) training set: every row, or one mean per class
// (references = "class_means"; k must then be at most the number of classes, and every class needs
// a row).
LabelledSet KnnReferenceRows(std::string_view where, std::string_view references, std::size_t k, LabelledSet set) {
  if (references != "class_means") return set;
  if (k > set.num_classes()) {
    throw std::invalid_argument(fmt::format(
        "{}: k = {} must be at most the {} class means (references = \"class_means\")", where, k, set.num_classes()));
  }
  try {
    return ReferencePatterns(set);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(fmt::format("{}: {}", where, e.what()));
  }
}

// One kNN query of the standardised z (dim values): in double over `set`, or, when `rows_f32`
// holds the rows, in float32 with z rounded to float32 (as the exported model computes it).
std::int32_t KnnQuery(const LabelledSet& set, std::span<const float> rows_f32, std::size_t k, std::span<const double> z,
                      std::span<double> out) {
  if (rows_f32.empty()) return KnnPredictProba(set.View(), k, z, out);
  std::array<float, 256> small{};
  std::vector<float> large;
  float* zf = small.data();
  if (z.size() > small.size()) {
    large.resize(z.size());
    zf = large.data();
  }
  for (std::size_t j = 0; j < z.size(); ++j) zf[j] = static_cast<float>(z[j]);
  const KnnModelViewF32 view{rows_f32, set.labels(), set.dim(), set.num_classes()};
  return KnnPredictProba<float, double>(view, k, std::span<const float>(zf, z.size()), out);
}

// The bounds a kNN's fit shares (kNN and the vote): k in 1..min(kMaxK, rows), classes <= kMaxClasses.
void CheckKnnFit(std::string_view where, std::size_t k, std::size_t rows, std::size_t num_classes) {
  if (k < 1 || k > kMaxK || k > rows) {
    throw std::invalid_argument(
        fmt::format("{}: k = {} must be in 1..min(kMaxK = {}, rows = {})", where, k, kMaxK, rows));
  }
  if (num_classes > kMaxClasses) {
    throw std::invalid_argument(
        fmt::format("{}: num_classes = {} exceeds kMaxClasses = {}", where, num_classes, kMaxClasses));
  }
}

}  // namespace

void KnnClassifier::Fit(std::span<const double> X_row_major, std::size_t rows, std::size_t dim,
                        std::span<const std::int32_t> y, std::size_t num_classes) {
  constexpr std::string_view kWhere = "KnnClassifier::Fit";
  ValidateFitInput(kWhere, X_row_major, rows, dim, y, num_classes);
  CheckKnnFit(kWhere, params_.k, rows, num_classes);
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
  set_ = KnnReferenceRows(kWhere, params_.references, params_.k, std::move(set));
  rows_f32_ = KnnRowsF32(params_.precision, set_.features());
  mean_ = std::move(mean);
  scale_ = std::move(scale);
  BuildFilter();
  if (progress_) progress_(1, 1);
}

bool KnnClassifier::AddClass(std::span<const double> X, std::size_t rows, std::size_t fitted_rows) {
  (void)fitted_rows;
  const std::size_t D = set_.dim(), C = set_.num_classes();
  if (D == 0) throw std::logic_error("KnnClassifier::AddClass: not fitted");
  if (X.size() != rows * D)
    throw std::invalid_argument("KnnClassifier::AddClass: the rows do not match the model's features");
  if (C + 1 > kMaxClasses)
    throw std::invalid_argument(
        fmt::format("KnnClassifier::AddClass: more than kMaxClasses = {} classes", kMaxClasses));
  LabelledSet fresh(D, 1);
  std::vector<double> z(D);
  for (std::size_t i = 0; i < rows; ++i) {
    for (std::size_t j = 0; j < D; ++j) {
      const double v = X[i * D + j];
      z[j] = params_.standardize ? (v - mean_[j]) / scale_[j] : v;
    }
    fresh.Add(z, 0);  // throws naming a non-finite value
  }
  if (params_.references == "class_means" && rows > 0) fresh = ReferencePatterns(fresh);
  LabelledSet grown(D, C + 1);
  for (std::size_t r = 0; r < set_.rows(); ++r) grown.Add(set_.Row(r), set_.Label(r));
  for (std::size_t r = 0; r < fresh.rows(); ++r) grown.Add(fresh.Row(r), static_cast<std::int32_t>(C));
  set_ = std::move(grown);
  rows_f32_ = KnnRowsF32(params_.precision, set_.features());
  BuildFilter();
  return true;
}

bool KnnClassifier::RemoveClass(std::size_t c, std::size_t fitted_rows) {
  (void)fitted_rows;
  const std::size_t D = set_.dim(), C = set_.num_classes();
  if (c >= C || C < 2) throw std::invalid_argument("KnnClassifier::RemoveClass: no such class, or the last one");
  LabelledSet kept(D, C - 1);
  for (std::size_t r = 0; r < set_.rows(); ++r) {
    const auto l = static_cast<std::size_t>(set_.Label(r));
    if (l != c) kept.Add(set_.Row(r), static_cast<std::int32_t>(l > c ? l - 1 : l));
  }
  if (kept.rows() < params_.k)
    throw std::invalid_argument(
        fmt::format("KnnClassifier::RemoveClass: {} rows would remain, fewer than k = {}", kept.rows(), params_.k));
  set_ = std::move(kept);
  rows_f32_ = KnnRowsF32(params_.precision, set_.features());
  BuildFilter();
  return true;
}

void KnnClassifier::BuildFilter() {
  filter_.reset();
  if (set_.rows() == 0 || !rows_f32_.empty()) return;  // the filter bounds double distances
  auto f = BuildKnnFilter(set_.View());
  if (f && ValidateKnnFilter(set_.View(), f->View()).has_value()) filter_ = std::move(f);
}

std::int32_t KnnClassifier::PredictStandardised(std::span<const double> z, std::span<double> out) const {
  if (!rows_f32_.empty()) return KnnQuery(set_, rows_f32_, params_.k, z, out);  // precision "float"
  if (filter_) return KnnPredictProbaFiltered(set_.View(), filter_->View(), params_.k, z, out);
  return KnnPredictProba(set_.View(), params_.k, z, out);
}

std::int32_t KnnClassifier::PredictProba(std::span<const double> x, std::span<double> out) const {
  CheckQuery("KnnClassifier::PredictProba", x, out);
  if (!params_.standardize) return PredictStandardised(x, out);
  const std::size_t dim = set_.dim();
  std::array<double, 256> small{};
  std::vector<double> large;
  double* z = small.data();
  if (dim > small.size()) {
    large.resize(dim);
    z = large.data();
  }
  for (std::size_t j = 0; j < dim; ++j) z[j] = (x[j] - mean_[j]) / scale_[j];
  return PredictStandardised(std::span<const double>(z, dim), out);
}

json KnnClassifier::ToJson() const {
  PayloadWriter io(Kind());
  KnnFields<PayloadWriter, KnnParams>(io, params_, set_.dim(), set_.num_classes(), set_.labels(), set_.features(),
                                      mean_, scale_);
  return std::move(io).Take();
}

std::unique_ptr<KnnClassifier> KnnClassifier::FromJson(const json& j) {
  auto c = std::make_unique<KnnClassifier>();
  PayloadReader io(j, c->Kind());
  std::size_t dim = 0, k = 0;
  std::vector<std::int32_t> labels;
  std::vector<double> features;
  KnnFields<PayloadReader, KnnParams>(io, c->params_, dim, k, labels, features, c->mean_, c->scale_);
  LabelledSet set(dim, k);
  for (std::size_t r = 0; r < labels.size(); ++r) {
    if (labels[r] < 0 || static_cast<std::size_t>(labels[r]) >= k) {
      io.Fail(fmt::format("labels[{}] = {} is not a class in 0..{}", r, labels[r], k - 1));
    }
    set.Add(std::span<const double>(features.data() + r * dim, dim), labels[r]);
  }
  c->set_ = std::move(set);
  c->rows_f32_ = KnnRowsF32(c->params_.precision, c->set_.features());
  c->BuildFilter();
  return c;
}

// ---- kNN vote over column groups (the foot-force method's fused descriptors)

std::vector<std::vector<std::size_t>> VoteGroupColumns(std::span<const std::size_t> groups, std::size_t dim) {
  if (groups.empty()) {
    std::vector<std::size_t> all(dim);
    for (std::size_t j = 0; j < dim; ++j) all[j] = j;
    return {all};
  }
  if (groups.size() != dim)
    throw std::invalid_argument(fmt::format("groups has {} entries for {} feature columns", groups.size(), dim));
  std::vector<std::vector<std::size_t>> columns;
  for (std::size_t j = 0; j < dim; ++j) {
    if (groups[j] >= kMaxVoteGroups)
      throw std::invalid_argument(
          fmt::format("groups[{}] = {} is not below kMaxVoteGroups = {}", j, groups[j], kMaxVoteGroups));
    if (groups[j] >= columns.size()) columns.resize(groups[j] + 1);
    columns[groups[j]].push_back(j);
  }
  for (std::size_t g = 0; g < columns.size(); ++g) {
    if (columns[g].empty())
      throw std::invalid_argument(
          fmt::format("group {} holds no column (groups are numbered 0..{} without gaps)", g, columns.size() - 1));
  }
  return columns;
}

void KnnVoteClassifier::Build(std::span<const double> z_rows, std::span<const std::int32_t> labels) {
  group_columns_ = VoteGroupColumns(params_.groups, dim_);
  sets_.clear();
  sets_f32_.clear();
  const std::size_t rows = labels.size();
  for (const auto& cols : group_columns_) {
    LabelledSet set(cols.size(), num_classes_);
    std::vector<double> x(cols.size());
    for (std::size_t r = 0; r < rows; ++r) {
      for (std::size_t i = 0; i < cols.size(); ++i) x[i] = z_rows[r * dim_ + cols[i]];
      set.Add(x, labels[r]);
    }
    sets_f32_.push_back(KnnRowsF32(params_.precision, set.features()));
    sets_.push_back(std::move(set));
  }
}

void KnnVoteClassifier::Fit(std::span<const double> X_row_major, std::size_t rows, std::size_t dim,
                            std::span<const std::int32_t> y, std::size_t num_classes) {
  constexpr std::string_view kWhere = "KnnVoteClassifier::Fit";
  ValidateFitInput(kWhere, X_row_major, rows, dim, y, num_classes);
  CheckKnnFit(kWhere, params_.k, rows, num_classes);
  try {
    (void)VoteGroupColumns(params_.groups, dim);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(fmt::format("{}: {}", kWhere, e.what()));
  }
  std::vector<double> mean, scale;
  if (params_.standardize) {
    mean.assign(dim, 0.0);
    scale.assign(dim, 1.0);
    for (std::size_t j = 0; j < dim; ++j) ColumnStandardisation(X_row_major, rows, dim, j, mean[j], scale[j]);
  }
  std::vector<double> z(rows * dim);
  for (std::size_t i = 0; i < rows * dim; ++i) {
    const std::size_t j = i % dim;
    z[i] = params_.standardize ? (X_row_major[i] - mean[j]) / scale[j] : X_row_major[i];
  }
  dim_ = dim;
  num_classes_ = num_classes;
  mean_ = std::move(mean);
  scale_ = std::move(scale);
  if (params_.references == "class_means") {
    // The class means over every column: each group's references are its columns of them.
    LabelledSet all(dim, num_classes);
    for (std::size_t i = 0; i < rows; ++i) all.Add(std::span<const double>(z.data() + i * dim, dim), y[i]);
    const LabelledSet means = KnnReferenceRows(kWhere, params_.references, params_.k, std::move(all));
    z = means.features();
    labels_ = means.labels();
  } else {
    labels_.assign(y.begin(), y.end());
  }
  Build(z, labels_);
  rows_ = std::move(z);
  if (progress_) progress_(1, 1);
}

std::int32_t KnnVoteClassifier::PredictProba(std::span<const double> x, std::span<double> out) const {
  CheckQuery("KnnVoteClassifier::PredictProba", x, out);
  std::vector<double> z(dim_);
  for (std::size_t j = 0; j < dim_; ++j) z[j] = params_.standardize ? (x[j] - mean_[j]) / scale_[j] : x[j];
  std::vector<double> shares(sets_.size() * num_classes_), xg;
  for (std::size_t g = 0; g < sets_.size(); ++g) {
    const auto& cols = group_columns_[g];
    xg.resize(cols.size());
    for (std::size_t i = 0; i < cols.size(); ++i) xg[i] = z[cols[i]];
    (void)KnnQuery(sets_[g], sets_f32_[g], params_.k, std::span<const double>(xg),
                   std::span<double>(shares.data() + g * num_classes_, num_classes_));
  }
  // The tie-break draw: seeded by the parameters' seed and the query's bits (QueryDrawSeed).
  core::SplitMix64 rng(QueryDrawSeed(params_.seed, x));
  return FuseDescriptorVotes<double>(shares, num_classes_, rng, out.first(num_classes_));
}

json KnnVoteClassifier::ToJson() const {
  PayloadWriter io(Kind());
  KnnFields<PayloadWriter, KnnVoteParams>(io, params_, dim_, num_classes_, labels_, rows_, mean_, scale_);
  return std::move(io).Take();
}

std::unique_ptr<KnnVoteClassifier> KnnVoteClassifier::FromJson(const json& j) {
  auto c = std::make_unique<KnnVoteClassifier>();
  PayloadReader io(j, c->Kind());
  KnnFields<PayloadReader, KnnVoteParams>(io, c->params_, c->dim_, c->num_classes_, c->labels_, c->rows_, c->mean_,
                                          c->scale_);
  for (std::size_t r = 0; r < c->labels_.size(); ++r) {
    if (c->labels_[r] < 0 || static_cast<std::size_t>(c->labels_[r]) >= c->num_classes_)
      io.Fail(fmt::format("labels[{}] = {} is not a class in 0..{}", r, c->labels_[r], c->num_classes_ - 1));
  }
  try {
    c->Build(c->rows_, c->labels_);
  } catch (const std::invalid_argument& e) {
    io.Fail(fmt::format("params.{}", e.what()));
  }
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

json SvmClassifier::ToJson() const { return WritePayload(Kind(), model_, params_); }

std::unique_ptr<SvmClassifier> SvmClassifier::FromJson(const json& j) {
  auto c = std::make_unique<SvmClassifier>();
  ReadPayload(j, c->Kind(), c->model_, c->params_);
  c->predictor_ = SvmPredictor(c->model_);
  return c;
}

// ---- MLP

void MlpClassifier::Fit(std::span<const double> X_row_major, std::size_t rows, std::size_t dim,
                        std::span<const std::int32_t> y, std::size_t num_classes) {
  model_ = TrainMlp(X_row_major, rows, dim, y, num_classes, params_, progress_);
}

std::int32_t MlpClassifier::PredictProba(std::span<const double> x, std::span<double> out) const {
  CheckQuery("MlpClassifier::PredictProba", x, out);
  return MlpPredictProba(model_, x, out);
}

json MlpClassifier::ToJson() const { return WritePayload(Kind(), model_, params_); }

std::unique_ptr<MlpClassifier> MlpClassifier::FromJson(const json& j) {
  auto c = std::make_unique<MlpClassifier>();
  ReadPayload(j, c->Kind(), c->model_, c->params_);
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

json LogisticRegressionClassifier::ToJson() const { return WritePayload(Kind(), model_, params_); }

std::unique_ptr<LogisticRegressionClassifier> LogisticRegressionClassifier::FromJson(const json& j) {
  auto c = std::make_unique<LogisticRegressionClassifier>();
  ReadPayload(j, c->Kind(), c->model_, c->params_);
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

json DecisionTreeClassifier::ToJson() const { return WritePayload(Kind(), model_, params_); }

std::unique_ptr<DecisionTreeClassifier> DecisionTreeClassifier::FromJson(const json& j) {
  auto c = std::make_unique<DecisionTreeClassifier>();
  ReadPayload(j, c->Kind(), c->model_, c->params_);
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

json XgboostClassifier::ToJson() const { return WritePayload(Kind(), model_, params_); }

std::unique_ptr<XgboostClassifier> XgboostClassifier::FromJson(const json& j) {
  auto c = std::make_unique<XgboostClassifier>();
  ReadPayload(j, c->Kind(), c->model_, c->params_);
  return c;
}

// ---- Factory, serialisation

namespace {

// The classifier of each ModelSpec alternative, in the order of kClassifierKinds.
using Classifiers =
    std::tuple<RandomForestClassifier, GaussianNbClassifier, KnnClassifier, SvmClassifier, MlpClassifier,
               LogisticRegressionClassifier, DecisionTreeClassifier, XgboostClassifier, KnnVoteClassifier>;

template <std::size_t... I>
constexpr bool MadeFromTheirSpecs(std::index_sequence<I...> /*alternatives*/) {
  return (
      std::is_constructible_v<std::tuple_element_t<I, Classifiers>, const std::variant_alternative_t<I, ModelSpec>&> &&
      ...);
}
static_assert(std::tuple_size_v<Classifiers> == std::variant_size_v<ModelSpec> &&
                  MadeFromTheirSpecs(std::make_index_sequence<std::variant_size_v<ModelSpec>>{}),
              "Classifiers and ModelSpec list the kinds in different orders");

template <class P, std::size_t I = 0>
constexpr std::size_t SpecIndex() {
  if constexpr (std::is_same_v<std::variant_alternative_t<I, ModelSpec>, P>) {
    return I;
  } else {
    return SpecIndex<P, I + 1>();
  }
}

// The classifier made from the parameters P.
template <class P>
using ClassifierOf = std::tuple_element_t<SpecIndex<P>(), Classifiers>;

template <std::size_t... I>
ModelSpec DefaultSpecAt(std::size_t i, std::index_sequence<I...> /*alternatives*/) {
  ModelSpec spec;
  ((i == I ? static_cast<void>(spec.emplace<I>()) : static_cast<void>(0)), ...);
  return spec;
}

}  // namespace

void DescribeModel(ModelSpec& spec, ConfigVisitor& v) {
  std::visit([&](auto& p) { Describe(p, v); }, spec);
}

nlohmann::json ModelSpecParams(const ModelSpec& spec) {
  return std::visit([](const auto& p) { return ParamsJson(p); }, spec);
}

std::unique_ptr<Classifier> MakeClassifier(const ModelSpec& spec) {
  return std::visit(
      [](const auto& params) -> std::unique_ptr<Classifier> {
        return std::make_unique<ClassifierOf<std::decay_t<decltype(params)>>>(params);
      },
      spec);
}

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
  const std::optional<ModelSpec> kind = DefaultModelSpec(t);
  if (!kind)
    Bad("classifier", fmt::format("field 'type' = \"{}\" is not one of {}", t, fmt::join(kClassifierKinds, ", ")));
  return std::visit(
      [&](const auto& params) -> std::unique_ptr<Classifier> {
        return ClassifierOf<std::decay_t<decltype(params)>>::FromJson(payload);
      },
      *kind);
}

}  // namespace underfoot::models::train
