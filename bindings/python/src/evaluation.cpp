// Bindings: underfoot.evaluation (docs/python.md). The metrics of eval/metrics.hpp (a confusion matrix
// and what it gives), the fold makers of eval/folds.hpp and eval/svm_grid_search.hpp (one fold index
// per group or row, as numpy arrays), and the foot-force evaluation of `underfoot evaluate` (its JSON
// result as a dict). Labels are validated here, so every bad input is a ValueError naming the argument
// and the element.
#include <fmt/format.h>
#include <pybind11/stl.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "common.hpp"
#include "underfoot/eval/folds.hpp"
#include "underfoot/eval/foot_force_eval.hpp"
#include "underfoot/eval/metrics.hpp"
#include "underfoot/eval/svm_grid_search.hpp"
#include "underfoot/features/foot_force_descriptors.hpp"
#include "underfoot/io/foot_force_csv.hpp"
#include "underfoot/models/knn.hpp"
#include "underfoot/pipelines/foot_force.hpp"

namespace underfoot::python {
namespace {

py::ssize_t Ssize(std::size_t n) { return static_cast<py::ssize_t>(n); }

/// A 1-D array of integers (any integer dtype, or a list of ints) as int64 values. Floats and bools
/// are refused rather than truncated; an empty array of any dtype is accepted.
std::vector<std::int64_t> Integers(py::handle obj, const char* name) {
  py::array a = py::array::ensure(obj);
  if (!a)
    throw py::value_error(
        fmt::format("{}: expected a 1-D array of integers, got {}", name, py::repr(obj).cast<std::string>()));
  if (a.ndim() != 1) throw py::value_error(fmt::format("{}: expected a 1-D array, got {}-D", name, a.ndim()));
  if (a.size() == 0) return {};
  const char kind = a.dtype().kind();
  if (kind != 'i' && kind != 'u') {
    throw py::value_error(
        fmt::format("{}: expected integers, got dtype {}", name, py::str(a.dtype()).cast<std::string>()));
  }
  const auto ints = Array<std::int64_t>::ensure(a);
  if (kind == 'u' && a.itemsize() == 8) {  // uint64 values above 2**63 would wrap to negative
    const auto raw = Array<std::uint64_t>::ensure(a);
    for (py::ssize_t i = 0; i < raw.size(); ++i) {
      if (raw.data()[i] > static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max()))
        throw py::value_error(fmt::format("{}[{}] = {} is too large", name, i, raw.data()[i]));
    }
  }
  return {ints.data(), ints.data() + ints.size()};
}

/// Class labels 0..limit-1 (limit 0: any non-negative int32) as int32.
std::vector<std::int32_t> Labels(py::handle obj, const char* name, std::size_t limit = 0) {
  const auto v = Integers(obj, name);
  std::vector<std::int32_t> out(v.size());
  for (std::size_t i = 0; i < v.size(); ++i) {
    if (v[i] < 0)
      throw py::value_error(fmt::format("{}[{}] = {} is negative (class labels are 0, 1, ...)", name, i, v[i]));
    if (limit != 0 && static_cast<std::uint64_t>(v[i]) >= limit)
      throw py::value_error(
          fmt::format("{}[{}] = {} is outside 0..{} (num_classes = {})", name, i, v[i], limit - 1, limit));
    if (v[i] > std::numeric_limits<std::int32_t>::max())
      throw py::value_error(fmt::format("{}[{}] = {} exceeds the int32 range of class labels", name, i, v[i]));
    out[i] = static_cast<std::int32_t>(v[i]);
  }
  return out;
}

void SameLength(std::size_t a, const char* a_name, std::size_t b, const char* b_name) {
  if (a != b) throw py::value_error(fmt::format("{} has {} elements, {} has {}", b_name, b, a_name, a));
}

/// Labels replaced by their rank among the distinct labels (0, 1, ...): the fold makers see the
/// same classes in the same order, so their result is unchanged, and a large label id costs nothing.
std::vector<std::int32_t> Ranked(const std::vector<std::int32_t>& labels) {
  std::vector<std::int32_t> distinct(labels);
  std::sort(distinct.begin(), distinct.end());
  distinct.erase(std::unique(distinct.begin(), distinct.end()), distinct.end());
  std::vector<std::int32_t> out(labels.size());
  for (std::size_t i = 0; i < labels.size(); ++i)
    out[i] =
        static_cast<std::int32_t>(std::lower_bound(distinct.begin(), distinct.end(), labels[i]) - distinct.begin());
  return out;
}

std::size_t Folds(std::int64_t n_folds) {
  if (n_folds < 2) throw py::value_error(fmt::format("n_folds = {} must be >= 2", n_folds));
  return static_cast<std::size_t>(n_folds);
}

py::array_t<std::int64_t> ToInt64(const std::vector<std::size_t>& v) {
  return ToNumpy(std::vector<std::int64_t>(v.begin(), v.end()));
}

// ---- Metrics

/// The confusion matrix of y_true against y_pred; num_classes None: one more than the largest label.
eval::ConfusionMatrix MakeConfusion(const py::object& y_true, const py::object& y_pred,
                                    const std::optional<std::int64_t>& num_classes) {
  constexpr std::int64_t kMaxClassCount = 1 << 16;
  if (num_classes && (*num_classes < 1 || *num_classes > kMaxClassCount))
    throw py::value_error(fmt::format("num_classes = {} must be in 1..{}", *num_classes, kMaxClassCount));
  const auto limit = num_classes ? static_cast<std::size_t>(*num_classes) : 0;
  const auto t = Labels(y_true, "y_true", limit);
  const auto p = Labels(y_pred, "y_pred", limit);
  SameLength(t.size(), "y_true", p.size(), "y_pred");
  std::size_t n = limit;
  if (!num_classes) {
    for (const auto v : t) n = std::max(n, static_cast<std::size_t>(v) + 1);
    for (const auto v : p) n = std::max(n, static_cast<std::size_t>(v) + 1);
    if (n > static_cast<std::size_t>(kMaxClassCount))
      throw py::value_error(
          fmt::format("the largest label {} gives more than {} classes; pass num_classes", n - 1, kMaxClassCount));
  }
  eval::ConfusionMatrix m(n);
  for (std::size_t i = 0; i < t.size(); ++i) m.Add(t[i], p[i]);
  return m;
}

template <class F>
py::array_t<double> PerClass(const eval::ConfusionMatrix& m, F f) {
  std::vector<double> v(m.num_classes());
  for (std::size_t c = 0; c < v.size(); ++c) v[c] = f(c);
  return ToNumpy(std::move(v));
}

py::array_t<std::int64_t> Counts(const eval::ConfusionMatrix& m) {
  const std::size_t n = m.num_classes();
  std::vector<std::int64_t> v(n * n);
  for (std::size_t t = 0; t < n; ++t)
    for (std::size_t p = 0; p < n; ++p) v[t * n + p] = static_cast<std::int64_t>(m.Count(t, p));
  return ToNumpy(std::move(v), {Ssize(n), Ssize(n)});
}

// ---- Folds

py::array_t<std::int64_t> StratifiedGroupFolds(const py::object& group_labels, std::int64_t n_folds,
                                               std::uint64_t seed) {
  const auto labels = Ranked(Labels(group_labels, "group_labels"));
  const auto folds = Folds(n_folds);
  return ToInt64(eval::StratifiedGroupFolds(labels, folds, seed));
}

py::array_t<std::int64_t> BalancedGroupFolds(const py::object& group_labels, const py::object& group_sizes,
                                             std::int64_t n_folds, std::uint64_t seed) {
  const auto labels = Ranked(Labels(group_labels, "group_labels"));
  const auto raw_sizes = Integers(group_sizes, "group_sizes");
  SameLength(labels.size(), "group_labels", raw_sizes.size(), "group_sizes");
  std::vector<std::size_t> sizes(raw_sizes.size());
  for (std::size_t i = 0; i < sizes.size(); ++i) {
    if (raw_sizes[i] < 0) throw py::value_error(fmt::format("group_sizes[{}] = {} is negative", i, raw_sizes[i]));
    sizes[i] = static_cast<std::size_t>(raw_sizes[i]);
  }
  const auto folds = Folds(n_folds);
  return ToInt64(eval::BalancedGroupFolds(labels, sizes, folds, seed));
}

py::array_t<std::int64_t> RepeatedStratifiedFolds(const py::object& y, std::int64_t n_folds, std::int64_t n_repeats,
                                                  std::uint64_t seed) {
  const auto labels = Labels(y, "y");
  const auto folds = Folds(n_folds);
  if (n_repeats < 1) throw py::value_error(fmt::format("n_repeats = {} must be >= 1", n_repeats));
  // The C++ check, with the caller's label in the message rather than its rank.
  std::map<std::int32_t, std::size_t> count;
  for (const auto l : labels) ++count[l];
  for (const auto& [label, rows] : count) {
    if (rows < folds)
      throw py::value_error(fmt::format("y: class {} has {} rows, fewer than n_folds = {}", label, rows, folds));
  }
  const auto ranked = Ranked(labels);
  std::vector<std::vector<std::size_t>> out;
  {
    py::gil_scoped_release release;
    out = eval::RepeatedStratifiedFolds(ranked, folds, static_cast<std::size_t>(n_repeats), seed);
  }
  std::vector<std::int64_t> flat;
  flat.reserve(out.size() * labels.size());
  for (const auto& r : out) flat.insert(flat.end(), r.begin(), r.end());
  return ToNumpy(std::move(flat), {Ssize(out.size()), Ssize(labels.size())});
}

/// Per-row folds through the rows' groups: groups in order of their id, each labelled by the most
/// common label of its rows (ties: the smaller label) and sized by its rows, as the recipe
/// evaluation does with runs (pipelines/recipe_eval.cpp).
py::array_t<std::int64_t> GroupFolds(const py::object& y, const py::object& groups, std::int64_t n_folds,
                                     std::uint64_t seed, bool balanced) {
  const auto labels = Labels(y, "y");
  const auto ids = Integers(groups, "groups");
  SameLength(labels.size(), "y", ids.size(), "groups");
  const auto folds = Folds(n_folds);
  std::vector<std::int64_t> distinct(ids);
  std::sort(distinct.begin(), distinct.end());
  distinct.erase(std::unique(distinct.begin(), distinct.end()), distinct.end());
  std::vector<std::size_t> group_of(ids.size());
  std::vector<std::map<std::int32_t, std::size_t>> votes(distinct.size());
  std::vector<std::size_t> sizes(distinct.size(), 0);
  for (std::size_t i = 0; i < ids.size(); ++i) {
    group_of[i] =
        static_cast<std::size_t>(std::lower_bound(distinct.begin(), distinct.end(), ids[i]) - distinct.begin());
    ++votes[group_of[i]][labels[i]];
    ++sizes[group_of[i]];
  }
  std::vector<std::int32_t> group_label(distinct.size());
  for (std::size_t g = 0; g < distinct.size(); ++g) {
    std::size_t best = 0;
    for (const auto& [label, n] : votes[g]) {
      if (n > best) {
        best = n;
        group_label[g] = label;
      }
    }
  }
  const auto ranked = Ranked(group_label);
  const auto group_fold =
      balanced ? eval::BalancedGroupFolds(ranked, sizes, folds, seed) : eval::StratifiedGroupFolds(ranked, folds, seed);
  std::vector<std::int64_t> out(ids.size());
  for (std::size_t i = 0; i < ids.size(); ++i) out[i] = static_cast<std::int64_t>(group_fold[group_of[i]]);
  return ToNumpy(std::move(out));
}

/// (train indices, test indices) per fold, for scikit-learn's cv= argument.
py::list FoldSplits(const py::object& folds, const std::optional<std::int64_t>& n_folds) {
  const auto f = Integers(folds, "folds");
  std::int64_t n = 0;
  for (std::size_t i = 0; i < f.size(); ++i) {
    if (f[i] < 0) throw py::value_error(fmt::format("folds[{}] = {} is negative", i, f[i]));
    n = std::max(n, f[i] + 1);
  }
  if (n_folds) {
    if (*n_folds < 1) throw py::value_error(fmt::format("n_folds = {} must be >= 1", *n_folds));
    if (n > *n_folds)
      throw py::value_error(
          fmt::format("folds holds fold {}, outside 0..{} (n_folds = {})", n - 1, *n_folds - 1, *n_folds));
    n = *n_folds;
  }
  py::list out;
  for (std::int64_t k = 0; k < n; ++k) {
    std::vector<std::int64_t> train, test;
    for (std::size_t i = 0; i < f.size(); ++i) (f[i] == k ? test : train).push_back(static_cast<std::int64_t>(i));
    out.append(py::make_tuple(ToNumpy(std::move(train)), ToNumpy(std::move(test))));
  }
  return out;
}

// ---- The foot-force evaluation (`underfoot evaluate --setup foot_force`)

struct FootForceOptions {
  std::size_t stride_samples = 76, window = 0, points = 20, warmup_strides = 2;
  std::string feet = "both", segmentation = "onset";
  bool quantise_8bit = false;
};

/// The CLI's feature options (src/cli/main.cpp, FeatureOptions) as a stride feature configuration.
features::StrideFeatureConfig FeatureConfig(const FootForceOptions& o) {
  if (o.stride_samples < 4 || o.stride_samples > 1024)
    throw py::value_error(fmt::format("stride_samples = {} must be in 4..1024", o.stride_samples));
  if (o.window > o.stride_samples)
    throw py::value_error(
        fmt::format("window = {} exceeds the stride length stride_samples = {}", o.window, o.stride_samples));
  if (o.points < 2 || o.points > 64) throw py::value_error(fmt::format("points = {} must be in 2..64", o.points));
  if (o.feet != "left" && o.feet != "right" && o.feet != "both")
    throw py::value_error(fmt::format("feet must be 'left', 'right' or 'both', got '{}'", o.feet));
  if (o.segmentation != "onset" && o.segmentation != "fixed")
    throw py::value_error(fmt::format("segmentation must be 'onset' or 'fixed', got '{}'", o.segmentation));
  auto c = pipelines::DefaultFootForceFeatures(o.stride_samples);
  if (o.window != 0) c.window_length = o.window;
  c.points = o.points;
  c.feet = o.feet == "left" ? features::FeetMode::kLeft
                            : (o.feet == "right" ? features::FeetMode::kRight : features::FeetMode::kBoth);
  c.segmenter.mode =
      o.segmentation == "onset" ? core::SegmentationMode::kContactOnset : core::SegmentationMode::kFixedCount;
  c.quantise_8bit = o.quantise_8bit;
  c.segmenter.warmup_strides = o.warmup_strides;
  return c;
}

/// Rows of (left, right) ADC counts with a label and a trial id each, as the CSV reader would make
/// them: a trial is a contiguous run of rows of one (label, trial); classes in order of appearance.
io::FootForceRecording FootForceRecordingFrom(const DoubleArray& signals, py::handle labels, py::handle trials,
                                              const std::vector<std::string>& class_names) {
  const MatrixView x = Matrix(signals, "signals");
  if (x.cols != 2)
    throw py::value_error(fmt::format("signals: expected 2 columns (left, right ADC counts), got {}", x.cols));
  if (class_names.empty()) throw py::value_error("class_names is empty");
  const auto y = Labels(labels, "labels", class_names.size());
  const auto t = Integers(trials, "trials");
  SameLength(x.rows, "signals", y.size(), "labels");
  SameLength(x.rows, "signals", t.size(), "trials");
  if (x.rows == 0) throw py::value_error("signals has no rows");
  io::FootForceRecording rec;
  for (std::size_t r = 0; r < x.rows; ++r) {
    std::array<std::uint16_t, 2> adc{};
    for (std::size_t c = 0; c < 2; ++c) {
      const double v = x.Row(r)[c];
      if (!(v >= 0.0 && v <= 1023.0 && v == std::floor(v)))
        throw py::value_error(fmt::format("signals[{}, {}] = {} is not an integer ADC count 0..1023", r, c, v));
      adc[c] = static_cast<std::uint16_t>(v);
    }
    if (t[r] < 0 || t[r] > 1000000000)
      throw py::value_error(fmt::format("trials[{}] = {} is not a trial id 0..1e9", r, t[r]));
    const std::string& label = class_names[static_cast<std::size_t>(y[r])];
    const int trial = static_cast<int>(t[r]);
    if (rec.trials.empty() || rec.trials.back().trial != trial || rec.trials.back().label != label) {
      for (const auto& tr : rec.trials) {
        if (tr.trial == trial && tr.label == label)
          throw py::value_error(fmt::format(
              "row {}: trial {} of '{}' started at row {} and resumes here; a trial's rows must be contiguous", r,
              trial, label, tr.first_line));
      }
      rec.trials.push_back({label, trial, {}, r});
      if (std::find(rec.classes.begin(), rec.classes.end(), label) == rec.classes.end()) rec.classes.push_back(label);
    }
    rec.trials.back().rows.push_back({static_cast<double>(rec.trials.back().rows.size()) / 20.0, adc[0], adc[1]});
  }
  if (rec.classes.size() > models::kMaxClasses)
    throw py::value_error(fmt::format("labels hold {} classes, the kNN evaluation supports at most {}",
                                      rec.classes.size(), models::kMaxClasses));
  return rec;
}

py::dict EvaluateFootForce(const DoubleArray& signals, py::handle labels, py::handle trials,
                           const std::vector<std::string>& class_names, const FootForceOptions& options,
                           eval::FootForceProtocol protocol,
                           const std::optional<std::vector<std::string>>& descriptors) {
  const auto config = FeatureConfig(options);
  if (descriptors) {
    if (descriptors->empty()) throw py::value_error("descriptors is empty");
    protocol.descriptors.clear();
    for (const auto& name : *descriptors) {
      const auto d = features::DescriptorFromName(name);
      if (!d)
        throw py::value_error(
            fmt::format("descriptors: unknown descriptor '{}' (known: rms, mav, var, wl, var_centred)", name));
      protocol.descriptors.push_back(*d);
    }
  }
  // Each kNN needs at least k training rows (models::KNearest only asserts it).
  const auto check_counts = [](std::size_t n, const char* name) {
    if (n < 1) throw py::value_error(fmt::format("{} = {} must be >= 1", name, n));
  };
  check_counts(protocol.binary_train_per_class, "binary_train_per_class");
  check_counts(protocol.binary_test_per_class, "binary_test_per_class");
  check_counts(protocol.multi_train_per_class, "multi_train_per_class");
  check_counts(protocol.multi_test_per_class, "multi_test_per_class");
  for (const auto k : protocol.ks) {
    if (k > 2 * protocol.binary_train_per_class)
      throw py::value_error(
          fmt::format("ks: k = {} exceeds the {} training strides of a one-vs-one pair (2 x binary_train_per_class)", k,
                      2 * protocol.binary_train_per_class));
  }
  const auto rec = FootForceRecordingFrom(signals, labels, trials, class_names);
  if (protocol.multi_k > rec.classes.size() * protocol.multi_train_per_class)
    throw py::value_error(fmt::format("multi_k = {} exceeds the {} training strides of the one-vs-all protocol",
                                      protocol.multi_k, rec.classes.size() * protocol.multi_train_per_class));
  nlohmann::json j;
  {
    py::gil_scoped_release release;
    const auto strides = pipelines::ExtractFootForceStrides(rec, config);
    const auto e = eval::EvaluateFootForce(strides, protocol);
    j = eval::FootForceEvaluationToJson(e);
    j["strides_extracted"] = strides.rows();
  }
  return ToPython(j).cast<py::dict>();
}

}  // namespace

void RegisterEvaluation(py::module_& m) {
  auto e = m.def_submodule(
      "evaluation",
      "Metrics (a confusion matrix and its accuracies, precision, recall, F1), fold assignments for grouped "
      "and repeated stratified cross-validation, and the foot-force evaluation of `underfoot evaluate`.");

  py::class_<eval::ConfusionMatrix>(
      e, "ConfusionMatrix",
      "Confusion matrix (eval::ConfusionMatrix): rows are the true class, columns the predicted one.")
      .def(
          py::init(&MakeConfusion), py::arg("y_true"), py::arg("y_pred"), py::arg("num_classes") = py::none(),
          "From integer labels 0..num_classes-1 (num_classes None: one more than the largest label). Raises ValueError "
          "naming the argument and element for a label out of range, a negative or non-integer label, or arrays of "
          "different lengths.")
      .def_property_readonly("num_classes", &eval::ConfusionMatrix::num_classes)
      .def_property_readonly("total", &eval::ConfusionMatrix::Total, "Number of samples.")
      .def_property_readonly("counts", &Counts,
                             "num_classes x num_classes int64 counts (sklearn.metrics.confusion_matrix).")
      .def_property_readonly(
          "row_normalised",
          [](const eval::ConfusionMatrix& c) {
            const std::size_t n = c.num_classes();
            std::vector<double> v(n * n);
            for (std::size_t t = 0; t < n; ++t)
              for (std::size_t p = 0; p < n; ++p) v[t * n + p] = c.RowNormalised(t, p);
            return ToNumpy(std::move(v), {Ssize(n), Ssize(n)});
          },
          "Each row divided by its sum (an empty row stays 0).")
      .def_property_readonly("accuracy", &eval::ConfusionMatrix::Accuracy, "Correct / total (0 when empty).")
      .def_property_readonly(
          "mean_diagonal_accuracy", &eval::ConfusionMatrix::MeanDiagonalAccuracy,
          "The foot-force method's multi-class accuracy: the mean over all num_classes of the row-normalised "
          "diagonal (a class without samples counts as 0; sklearn's balanced_accuracy_score leaves such a "
          "class out).")
      .def_property_readonly("average_precision", &eval::ConfusionMatrix::AveragePrecision,
                             "Mean of the per-class precisions (macro precision).")
      .def_property_readonly(
          "precision",
          [](const eval::ConfusionMatrix& c) { return PerClass(c, [&](std::size_t k) { return c.Precision(k); }); },
          "Per class TP / column sum; 0 for a class never predicted (sklearn's zero_division=0).")
      .def_property_readonly(
          "recall",
          [](const eval::ConfusionMatrix& c) { return PerClass(c, [&](std::size_t k) { return c.Recall(k); }); },
          "Per class TP / row sum; 0 for a class without samples.")
      .def_property_readonly(
          "f1", [](const eval::ConfusionMatrix& c) { return PerClass(c, [&](std::size_t k) { return c.F1(k); }); },
          "Per class 2 P R / (P + R); 0 when both are 0.")
      .def_property_readonly(
          "support",
          [](const eval::ConfusionMatrix& c) {
            std::vector<std::int64_t> v(c.num_classes());
            for (std::size_t k = 0; k < v.size(); ++k) v[k] = static_cast<std::int64_t>(c.Support(k));
            return ToNumpy(std::move(v));
          },
          "Per class number of true samples (row sums), int64.")
      .def("__repr__", [](const eval::ConfusionMatrix& c) {
        return fmt::format("ConfusionMatrix(num_classes={}, total={}, accuracy={:.4f})", c.num_classes(), c.Total(),
                           c.Accuracy());
      });

  e.def(
      "confusion_matrix",
      [](const py::object& y_true, const py::object& y_pred, const std::optional<std::int64_t>& num_classes) {
        return Counts(MakeConfusion(y_true, y_pred, num_classes));
      },
      py::arg("y_true"), py::arg("y_pred"), py::arg("num_classes") = py::none(),
      "The num_classes x num_classes int64 counts of ConfusionMatrix(y_true, y_pred, num_classes).counts.");

  e.def("stratified_group_folds", &StratifiedGroupFolds, py::arg("group_labels"), py::arg("n_folds"),
        py::arg("seed") = 1,
        "eval::StratifiedGroupFolds: the fold (int64, 0..n_folds-1) of each group, given each group's class "
        "(non-negative "
        "integers; only their order matters). Per class, in increasing label order, the class's groups in a seeded "
        "Fisher-Yates order (SplitMix64) are dealt round-robin, each class continuing where the previous one stopped.");
  e.def("balanced_group_folds", &BalancedGroupFolds, py::arg("group_labels"), py::arg("group_sizes"),
        py::arg("n_folds"), py::arg("seed") = 1,
        "eval::BalancedGroupFolds: the fold (int64) of each group, given its class and size (e.g. windows). Per class, "
        "its "
        "groups in a seeded order, then stably by size, largest first, each go to the fold with the fewest samples of "
        "that class (ties: fewest samples of all classes, then the lowest fold).");
  e.def(
      "repeated_stratified_folds", &RepeatedStratifiedFolds, py::arg("y"), py::arg("n_folds"), py::arg("n_repeats") = 1,
      py::arg("seed") = 1,
      "eval::RepeatedStratifiedFolds: n_repeats x rows int64 folds, each repeat a stratified k-fold of the rows "
      "(stratified_group_folds with one group per row, seeded with the repeat's SplitMix64 output). Raises ValueError "
      "when a class has fewer rows than n_folds.");
  e.def(
      "group_folds", &GroupFolds, py::arg("y"), py::arg("groups"), py::arg("n_folds"), py::arg("seed") = 1,
      py::arg("balanced") = true,
      "The fold (int64) of each row through its group (any integer ids, e.g. the run of a window): groups in order of "
      "id, each labelled by its rows' most common label and sized by its rows, then balanced_group_folds "
      "(balanced=True, "
      "the recipe evaluation's protocol (b)) or stratified_group_folds. A group is never split across folds.");
  e.def(
      "fold_splits", &FoldSplits, py::arg("folds"), py::arg("n_folds") = py::none(),
      "[(train_indices, test_indices)] per fold 0..n_folds-1 of a fold-per-row array (n_folds None: one more than the "
      "largest fold), for scikit-learn's cv= argument.");

  const FootForceOptions fo;
  const eval::FootForceProtocol fp;
  e.def(
      "evaluate_foot_force",
      [](const DoubleArray& signals, const py::object& labels, const py::object& trials,
         const std::vector<std::string>& class_names, std::size_t stride_samples, std::size_t window,
         std::size_t points, const std::string& feet, const std::string& segmentation, bool quantise_8bit,
         std::size_t warmup_strides, std::uint64_t seed, const std::string& positive,
         std::size_t binary_train_per_class, std::size_t binary_test_per_class, std::size_t multi_train_per_class,
         std::size_t multi_test_per_class, const std::vector<std::size_t>& ks, std::size_t multi_k,
         const std::optional<std::vector<std::string>>& descriptors) {
        const FootForceOptions o{stride_samples, window, points, warmup_strides, feet, segmentation, quantise_8bit};
        eval::FootForceProtocol p;
        p.seed = seed;
        p.positive = positive;
        p.binary_train_per_class = binary_train_per_class;
        p.binary_test_per_class = binary_test_per_class;
        p.multi_train_per_class = multi_train_per_class;
        p.multi_test_per_class = multi_test_per_class;
        p.ks = ks;
        p.multi_k = multi_k;
        return EvaluateFootForce(signals, labels, trials, class_names, o, p, descriptors);
      },
      py::arg("signals"), py::arg("labels"), py::arg("trials"), py::arg("class_names"), py::kw_only(),
      py::arg("stride_samples") = fo.stride_samples, py::arg("window") = fo.window, py::arg("points") = fo.points,
      py::arg("feet") = fo.feet, py::arg("segmentation") = fo.segmentation, py::arg("quantise_8bit") = fo.quantise_8bit,
      py::arg("warmup_strides") = fo.warmup_strides, py::arg("seed") = fp.seed, py::arg("positive") = fp.positive,
      py::arg("binary_train_per_class") = fp.binary_train_per_class,
      py::arg("binary_test_per_class") = fp.binary_test_per_class,
      py::arg("multi_train_per_class") = fp.multi_train_per_class,
      py::arg("multi_test_per_class") = fp.multi_test_per_class, py::arg("ks") = fp.ks, py::arg("multi_k") = fp.multi_k,
      py::arg("descriptors") = py::none(),
      "The foot-force evaluation of `underfoot evaluate --setup foot_force` (docs/foot_force.md): strides extracted "
      "with "
      "the CLI's feature options (stride_samples = M, window = N (0: M/2), points = d, feet, segmentation, "
      "quantise_8bit, "
      "warmup_strides), then eval::EvaluateFootForce: (a) one-vs-one, (b) one-vs-all, (c) fused, (d) online. Input: "
      "signals (rows x 2 integer ADC counts 0..1023, left and right), labels (index into class_names) and trials per "
      "row, "
      "e.g. the dict of underfoot.sim.foot_force(). seed: the fused vote's tie-break seed, as the CLI's --seed. "
      "descriptors: names among rms, mav, var, wl, var_centred (None: the published four). Returns the CLI's JSON "
      "result "
      "(eval::FootForceEvaluationToJson, plus 'strides_extracted') as a dict.");
}

}  // namespace underfoot::python
