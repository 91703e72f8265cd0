#include "underfoot/models/train/xgboost_train.hpp"

#include <fmt/format.h>
#include <xgboost/c_api.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>

#include "underfoot/models/train/class_map.hpp"
#include "underfoot/models/train/fit_input.hpp"
#include "underfoot/models/train/xgboost_model_check.hpp"

namespace underfoot::models::train {
namespace {

/// Throws with xgboost's own message when a C API call fails (they return -1).
void Check(int rc, const char* call) {
  if (rc != 0) throw std::runtime_error(fmt::format("xgboost {} failed: {}", call, XGBGetLastError()));
}

struct DMatrixDeleter {
  void operator()(void* h) const { XGDMatrixFree(h); }
};
using DMatrixPtr = std::unique_ptr<void, DMatrixDeleter>;

DMatrixPtr MakeDMatrix(std::span<const double> X, std::size_t rows, std::size_t dim) {
  std::vector<float> xf(X.size());
  std::transform(X.begin(), X.end(), xf.begin(), [](double v) { return static_cast<float>(v); });
  DMatrixHandle h = nullptr;
  Check(XGDMatrixCreateFromMat(xf.data(), static_cast<bst_ulong>(rows), static_cast<bst_ulong>(dim),
                               std::numeric_limits<float>::quiet_NaN(), &h),
        "XGDMatrixCreateFromMat");
  return DMatrixPtr(h);
}

/// The proxy DMatrix XGBoosterPredictFromDense fills with the query's array interface: one per
/// thread, made on first use and kept (with a null proxy xgboost makes one per call, which doubled
/// the cost of a single-row prediction: 14 us instead of 7 us in a release build here).
DMatrixHandle ThreadProxy() {
  thread_local const DMatrixPtr proxy = [] {
    DMatrixHandle h = nullptr;
    Check(XGProxyDMatrixCreate(&h), "XGProxyDMatrixCreate");
    return DMatrixPtr(h);
  }();
  return proxy.get();
}

constexpr const char* kMarginConfig =
    R"({"type": 1, "training": false, "iteration_begin": 0, "iteration_end": 0, "strict_shape": false, "missing": NaN, "cache_id": 0})";

// The softmax of a prediction as this model has always computed it: the maximum of the margins
// from the first, the predicted class the largest margin (class_map.hpp, SoftmaxVariant).
constexpr SoftmaxVariant kXgboostSoftmax{SoftmaxVariant::MaxFrom::kFirstScore, SoftmaxVariant::ArgmaxOf::kScores};

constexpr std::string_view kBase64 = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";

}  // namespace

void ValidateXgboostParams(const char* where, const XgboostParams& p) {
  const auto fail = [&](const char* name, const std::string& v, const char* rule) {
    throw std::invalid_argument(fmt::format("{}: params.{} = {} must be {}", where, name, v, rule));
  };
  if (p.num_rounds == 0) fail("num_rounds", "0", ">= 1");
  if (p.max_depth == 0) fail("max_depth", "0", ">= 1");
  if (!(p.eta > 0.0 && p.eta <= 1.0)) fail("eta", fmt::format("{}", p.eta), "in (0, 1]");
  if (!(p.subsample > 0.0 && p.subsample <= 1.0)) fail("subsample", fmt::format("{}", p.subsample), "in (0, 1]");
  if (!(p.colsample > 0.0 && p.colsample <= 1.0)) fail("colsample", fmt::format("{}", p.colsample), "in (0, 1]");
  if (!(p.min_child_weight >= 0.0) || !std::isfinite(p.min_child_weight)) {
    fail("min_child_weight", fmt::format("{}", p.min_child_weight), "a finite number >= 0");
  }
  if (!(p.lambda >= 0.0) || !std::isfinite(p.lambda))
    fail("lambda", fmt::format("{}", p.lambda), "a finite number >= 0");
  if (p.seed > static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max()))
    fail("seed", std::to_string(p.seed), "< 2^63");
  if (p.nthread == 0 || p.nthread > 1024) fail("nthread", std::to_string(p.nthread), "in 1..1024");
  if (p.tree_method != "hist" && p.tree_method != "approx" && p.tree_method != "exact") {
    fail("tree_method", "\"" + p.tree_method + "\"", "one of hist, approx, exact");
  }
}

std::vector<std::pair<std::string, std::string>> XgboostBoosterParams(const XgboostParams& p, std::size_t k) {
  // fmt's {} of a double is the shortest round-trip form: xgboost parses the same value.
  return {{"objective", "multi:softprob"},
          {"num_class", std::to_string(k)},
          {"max_depth", std::to_string(p.max_depth)},
          {"eta", fmt::format("{}", p.eta)},
          {"subsample", fmt::format("{}", p.subsample)},
          {"colsample_bytree", fmt::format("{}", p.colsample)},
          {"min_child_weight", fmt::format("{}", p.min_child_weight)},
          {"lambda", fmt::format("{}", p.lambda)},
          {"seed", std::to_string(p.seed)},
          {"nthread", std::to_string(p.nthread)},
          {"tree_method", p.tree_method},
          {"verbosity", "0"}};
}

// ---- XgboostBooster

XgboostBooster::XgboostBooster(XgboostBooster&& o) noexcept : handle_(o.handle_), num_outputs_(o.num_outputs_) {
  o.handle_ = nullptr;
}

XgboostBooster& XgboostBooster::operator=(XgboostBooster&& o) noexcept {
  if (this != &o) {
    if (handle_ != nullptr) XGBoosterFree(handle_);
    handle_ = o.handle_;
    num_outputs_ = o.num_outputs_;
    o.handle_ = nullptr;
  }
  return *this;
}

XgboostBooster::~XgboostBooster() {
  if (handle_ != nullptr) XGBoosterFree(handle_);
}

XgboostBooster XgboostBooster::Train(std::span<const double> X, std::size_t rows, std::size_t dim,
                                     std::span<const float> labels, std::size_t num_outputs,
                                     const XgboostParams& params, const FitProgress& progress) {
  DMatrixPtr train = MakeDMatrix(X, rows, dim);
  Check(XGDMatrixSetFloatInfo(train.get(), "label", labels.data(), static_cast<bst_ulong>(rows)),
        "XGDMatrixSetFloatInfo(label)");
  DMatrixHandle cache[] = {train.get()};
  BoosterHandle h = nullptr;
  Check(XGBoosterCreate(cache, 1, &h), "XGBoosterCreate");
  XgboostBooster b(h, num_outputs);
  for (const auto& [name, value] : XgboostBoosterParams(params, num_outputs)) {
    Check(XGBoosterSetParam(h, name.c_str(), value.c_str()), "XGBoosterSetParam");
  }
  for (std::size_t round = 0; round < params.num_rounds; ++round) {
    Check(XGBoosterUpdateOneIter(h, static_cast<int>(round), train.get()), "XGBoosterUpdateOneIter");
    if (progress) progress(round + 1, params.num_rounds);
  }
  return b;
}

XgboostBooster XgboostBooster::Load(std::span<const std::uint8_t> bytes, std::size_t num_outputs) {
  // libxgboost trusts the bytes (its reader allocates what a length field says; its predictor follows
  // child indices unchecked): they must first read as bounded UBJSON holding the kind of model Train makes.
  try {
    CheckXgboostModel(ReadUbjson(bytes), num_outputs);
  } catch (const std::exception& e) {  // std::invalid_argument naming the byte or field
    throw std::runtime_error(fmt::format("xgboost booster: {}", e.what()));
  }
  BoosterHandle h = nullptr;
  Check(XGBoosterCreate(nullptr, 0, &h), "XGBoosterCreate");
  XgboostBooster b(h, num_outputs);
  Check(XGBoosterLoadModelFromBuffer(h, bytes.data(), static_cast<bst_ulong>(bytes.size())),
        "XGBoosterLoadModelFromBuffer");
  // nthread is not part of the saved model; unset, xgboost would start an OpenMP team of every
  // core for each single-row prediction (9 ms a call instead of ~20 us on a busy 2-core machine).
  Check(XGBoosterSetParam(h, "nthread", "1"), "XGBoosterSetParam(nthread)");
  Check(XGBoosterSetParam(h, "verbosity", "0"), "XGBoosterSetParam(verbosity)");
  // The model must predict num_outputs margins per row.
  const std::size_t dim = b.NumFeatures();
  if (dim == 0) throw std::runtime_error("xgboost booster: the model has no features");
  const std::vector<double> zeros(dim, 0.0);
  const std::string array = fmt::format(R"({{"data": [{}, true], "shape": [1, {}], "typestr": "<f8", "version": 3}})",
                                        reinterpret_cast<std::uintptr_t>(zeros.data()), dim);
  const bst_ulong* shape = nullptr;
  bst_ulong ndim = 0;
  const float* result = nullptr;
  Check(XGBoosterPredictFromDense(h, array.c_str(), kMarginConfig, nullptr, &shape, &ndim, &result),
        "XGBoosterPredictFromDense");
  bst_ulong total = 1;
  for (bst_ulong d = 0; d < ndim; ++d) total *= shape[d];
  if (total != num_outputs) {
    throw std::runtime_error(
        fmt::format("xgboost booster: predicts {} values per row, expected {} classes", total, num_outputs));
  }
  return b;
}

std::vector<std::uint8_t> XgboostBooster::Save() const {
  bst_ulong len = 0;
  const char* data = nullptr;
  Check(XGBoosterSaveModelToBuffer(handle_, R"({"format": "ubj"})", &len, &data), "XGBoosterSaveModelToBuffer");
  const auto* p = reinterpret_cast<const std::uint8_t*>(data);
  return {p, p + len};
}

std::string XgboostBooster::SaveJson() const {
  bst_ulong len = 0;
  const char* data = nullptr;
  Check(XGBoosterSaveModelToBuffer(handle_, R"({"format": "json"})", &len, &data), "XGBoosterSaveModelToBuffer");
  return {data, static_cast<std::size_t>(len)};
}

std::size_t XgboostBooster::NumFeatures() const {
  bst_ulong n = 0;
  Check(XGBoosterGetNumFeature(handle_, &n), "XGBoosterGetNumFeature");
  return static_cast<std::size_t>(n);
}

std::size_t XgboostBooster::BoostedRounds() const {
  int n = 0;
  Check(XGBoosterBoostedRounds(handle_, &n), "XGBoosterBoostedRounds");
  return static_cast<std::size_t>(n);
}

void XgboostBooster::Margins(std::span<const double> x, std::span<float> out) const {
  // __array_interface__ (version 3) of one row of doubles; xgboost reads it in place (no copy
  // into a DMatrix) and converts each value to float, as a DMatrix would.
  std::array<char, 160> array{};
  const auto written = fmt::format_to_n(array.data(), array.size() - 1,
                                        R"({{"data": [{}, true], "shape": [1, {}], "typestr": "<f8", "version": 3}})",
                                        reinterpret_cast<std::uintptr_t>(x.data()), x.size());
  if (written.size >= array.size()) throw std::logic_error("xgboost array interface string too long");
  const bst_ulong* shape = nullptr;
  bst_ulong ndim = 0;
  const float* result = nullptr;
  Check(XGBoosterPredictFromDense(handle_, array.data(), kMarginConfig, ThreadProxy(), &shape, &ndim, &result),
        "XGBoosterPredictFromDense");
  std::copy_n(result, num_outputs_, out.begin());
}

std::vector<float> XgboostBooster::MarginsBatch(std::span<const double> X, std::size_t rows, std::size_t dim) const {
  DMatrixPtr m = MakeDMatrix(X, rows, dim);
  const bst_ulong* shape = nullptr;
  bst_ulong ndim = 0;
  const float* result = nullptr;
  Check(XGBoosterPredictFromDMatrix(handle_, m.get(), kMarginConfig, &shape, &ndim, &result),
        "XGBoosterPredictFromDMatrix");
  return {result, result + rows * num_outputs_};
}

// ---- Model

XgboostModel TrainXgboost(std::span<const double> X, std::size_t rows, std::size_t dim, std::span<const std::int32_t> y,
                          std::size_t num_classes, const XgboostParams& params, const FitProgress& progress) {
  constexpr const char* kWhere = "TrainXgboost";
  ValidateFitInput(kWhere, X, rows, dim, y, num_classes);
  ValidateXgboostParams(kWhere, params);
  XgboostModel m;
  const ClassMap map = StartTraining(m, dim, y, num_classes);
  if (m.classes.size() == 1) {
    if (progress) progress(params.num_rounds, params.num_rounds);
    return m;
  }
  std::vector<float> labels(rows);
  for (std::size_t i = 0; i < rows; ++i) labels[i] = static_cast<float>(map.Output(y[i]));
  const XgboostBooster trained = XgboostBooster::Train(X, rows, dim, labels, m.classes.size(), params, progress);
  // Predict through a booster loaded from the saved bytes, as a model read from a file does.
  m.ubj = trained.Save();
  m.booster = XgboostBooster::Load(m.ubj, m.classes.size());
  return m;
}

std::int32_t XgboostPredictProba(const XgboostModel& m, std::span<const double> x, std::span<double> out) {
  if (const auto only = StartPrediction(m.classes, m.num_classes, out)) return *only;
  const std::size_t k = m.classes.size();
  std::array<float, 256> small{};
  std::array<double, 256> small_scores{};
  std::vector<float> large;
  std::vector<double> large_scores;
  float* margin = small.data();
  double* score = small_scores.data();
  if (k > small.size()) {
    large.resize(k);
    large_scores.resize(k);
    margin = large.data();
    score = large_scores.data();
  }
  m.booster.Margins(x, std::span<float>(margin, k));
  // multi:softprob's probabilities, p_u = exp(f_u - max f) / sum_v exp(f_v - max f), in double (the
  // float margins convert exactly).
  std::copy_n(margin, k, score);
  return SoftmaxToClasses(m.classes, std::span<double>(score, k), kXgboostSoftmax, out);
}

// ---- Base64 (RFC 4648 section 4)

std::string Base64Encode(std::span<const std::uint8_t> bytes) {
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  for (std::size_t i = 0; i < bytes.size(); i += 3) {
    const std::size_t n = std::min<std::size_t>(3, bytes.size() - i);
    std::uint32_t v = static_cast<std::uint32_t>(bytes[i]) << 16U;
    if (n > 1) v |= static_cast<std::uint32_t>(bytes[i + 1]) << 8U;
    if (n > 2) v |= bytes[i + 2];
    out.push_back(kBase64[(v >> 18U) & 63U]);
    out.push_back(kBase64[(v >> 12U) & 63U]);
    out.push_back(n > 1 ? kBase64[(v >> 6U) & 63U] : '=');
    out.push_back(n > 2 ? kBase64[v & 63U] : '=');
  }
  return out;
}

std::vector<std::uint8_t> Base64Decode(std::string_view text) {
  if (text.size() % 4 != 0)
    throw std::invalid_argument(fmt::format("base64 text has {} characters, not a multiple of 4", text.size()));
  std::vector<std::uint8_t> out;
  out.reserve(text.size() / 4 * 3);
  for (std::size_t i = 0; i < text.size(); i += 4) {
    std::uint32_t v = 0;
    std::size_t pad = 0;
    for (std::size_t q = 0; q < 4; ++q) {
      const char ch = text[i + q];
      std::uint32_t d = 0;
      if (ch == '=' && i + 4 == text.size() && q >= 2) {
        ++pad;
      } else {
        const auto pos = kBase64.find(ch);
        if (pos == std::string_view::npos || pad > 0) {
          throw std::invalid_argument(
              fmt::format("base64 text: character {} at offset {} is not allowed", static_cast<int>(ch), i + q));
        }
        d = static_cast<std::uint32_t>(pos);
      }
      v = (v << 6U) | d;
    }
    out.push_back(static_cast<std::uint8_t>(v >> 16U));
    if (pad < 2) out.push_back(static_cast<std::uint8_t>((v >> 8U) & 0xFFU));
    if (pad < 1) out.push_back(static_cast<std::uint8_t>(v & 0xFFU));
  }
  return out;
}

}  // namespace underfoot::models::train
