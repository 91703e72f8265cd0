#pragma once
/// Gradient-boosted trees through Debian's libxgboost 1.7 C API (T. Chen, C. Guestrin, "XGBoost: A
/// scalable tree boosting system", KDD 2016): objective multi:softprob over the classes that have
/// training rows, trained round by round with XGBoosterUpdateOneIter. The booster is owned by
/// XgboostBooster (RAII); every XG* return code is checked and a failure throws
/// std::runtime_error with XGBGetLastError().
///
/// Probabilities: the booster's margins (the summed leaf values in float, plus base_score) are
/// read with in-place prediction (XGBoosterPredictFromDense over an __array_interface__ string
/// and a per-thread proxy DMatrix: no DMatrix built per call) and turned into probabilities by a softmax in double, so
/// they sum to 1 to rounding; python xgboost's predict_proba computes the same softmax in float (difference ~1e-7).
#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "underfoot/models/train/random_forest_train.hpp"  // FitProgress

namespace underfoot::models::train {

struct XgboostParams {
  /// Boosting rounds (one tree per trained class per round), >= 1.
  std::size_t num_rounds = 100;
  /// Largest tree depth (xgboost's max_depth), >= 1.
  std::size_t max_depth = 6;
  /// Shrinkage (xgboost's eta), in (0, 1].
  double eta = 0.3;
  /// Row subsampling per tree (subsample), in (0, 1].
  double subsample = 1.0;
  /// Feature subsampling per tree (colsample_bytree), in (0, 1].
  double colsample = 1.0;
  /// Smallest hessian sum in a child (min_child_weight), >= 0.
  double min_child_weight = 1.0;
  /// L2 penalty on leaf weights (xgboost's lambda), >= 0.
  double lambda = 1.0;
  /// xgboost's seed (subsampling).
  std::uint64_t seed = 1;
  /// OpenMP threads of xgboost (nthread), >= 1.
  std::size_t nthread = 1;
  /// xgboost's tree_method: "hist" (default), "approx" or "exact".
  std::string tree_method = "hist";

  bool operator==(const XgboostParams&) const = default;
};

/// Throws std::invalid_argument naming the first parameter out of range; `where` starts it.
void ValidateXgboostParams(const char* where, const XgboostParams& params);

/// The xgboost parameters as (name, value) strings, in the order they are set on the booster
/// (objective, num_class, the params above, verbosity 0); for the python peer.
std::vector<std::pair<std::string, std::string>> XgboostBoosterParams(const XgboostParams& params,
                                                                      std::size_t num_trained_classes);

/// Owns one BoosterHandle (XGBoosterFree in the destructor). Predictions are const and may run
/// concurrently (xgboost's in-place prediction is thread-safe; its output buffer is thread-local).
class XgboostBooster {
 public:
  XgboostBooster() = default;
  XgboostBooster(XgboostBooster&& other) noexcept;
  XgboostBooster& operator=(XgboostBooster&& other) noexcept;
  XgboostBooster(const XgboostBooster&) = delete;
  XgboostBooster& operator=(const XgboostBooster&) = delete;
  ~XgboostBooster();

  /// Trains on row-major float-convertible X with labels 0..num_outputs-1 (python's xgb.train).
  static XgboostBooster Train(std::span<const double> X_row_major, std::size_t rows, std::size_t dim,
                              std::span<const float> labels, std::size_t num_outputs, const XgboostParams& params,
                              const FitProgress& progress);
  /// Loads a booster from XGBoosterSaveModelToBuffer UBJ bytes that must predict num_outputs (>= 2)
  /// margins per row, for prediction on one thread (nthread 1). The bytes are checked first
  /// (ReadUbjson, CheckXgboostModel: xgboost_model_check.hpp), since libxgboost would crash on some
  /// damaged ones; throws std::runtime_error naming the field or byte, with xgboost's message if it
  /// refuses them, or naming the mismatch.
  static XgboostBooster Load(std::span<const std::uint8_t> bytes, std::size_t num_outputs);
  /// The model as UBJSON bytes (XGBoosterSaveModelToBuffer, {"format": "ubj"}).
  [[nodiscard]] std::vector<std::uint8_t> Save() const;
  /// The model as xgboost's own JSON text ({"format": "json"}), for inspection and as the
  /// reference the UBJSON reader (xgboost_model_check.hpp) is tested against.
  [[nodiscard]] std::string SaveJson() const;

  [[nodiscard]] bool Empty() const { return handle_ == nullptr; }
  [[nodiscard]] std::size_t NumFeatures() const;
  [[nodiscard]] std::size_t BoostedRounds() const;
  /// Margins of one row (num_outputs floats): in-place prediction (XGBoosterPredictFromDense over
  /// an __array_interface__ string pointing at x) through a per-thread proxy DMatrix, so no
  /// DMatrix is built per call.
  void Margins(std::span<const double> x, std::span<float> out) const;
  /// Margins of many rows through a DMatrix (XGBoosterPredictFromDMatrix), rows x num_outputs.
  [[nodiscard]] std::vector<float> MarginsBatch(std::span<const double> X_row_major, std::size_t rows,
                                                std::size_t dim) const;

 private:
  XgboostBooster(void* handle, std::size_t num_outputs) : handle_(handle), num_outputs_(num_outputs) {}
  void* handle_ = nullptr;  // BoosterHandle
  std::size_t num_outputs_ = 0;
};

struct XgboostModel {
  std::size_t dim = 0;
  std::size_t num_classes = 0;
  /// The classes with training rows, ascending: booster output u is class classes[u]. One
  /// trained class: no booster (probability 1).
  std::vector<std::int32_t> classes;
  /// The booster's UBJSON bytes (what the payload stores); `booster` was loaded from exactly these,
  /// so a model read from a file predicts bit-identically.
  std::vector<std::uint8_t> ubj;
  XgboostBooster booster;
};

/// Trains on row-major X (rows x dim); input checks as ValidateFitInput.
XgboostModel TrainXgboost(std::span<const double> X_row_major, std::size_t rows, std::size_t dim,
                          std::span<const std::int32_t> y, std::size_t num_classes, const XgboostParams& params = {},
                          const FitProgress& progress = {});

/// Writes num_classes probabilities (softmax in double of the margins; 0 for classes without rows)
/// and returns their argmax (ties to the smallest class).
std::int32_t XgboostPredictProba(const XgboostModel& model, std::span<const double> x, std::span<double> out);

/// Base64 (RFC 4648, with padding) for the booster bytes in the JSON payload. Decode throws
/// std::invalid_argument on a character outside the alphabet or a bad length.
std::string Base64Encode(std::span<const std::uint8_t> bytes);
std::vector<std::uint8_t> Base64Decode(std::string_view text);

}  // namespace underfoot::models::train
