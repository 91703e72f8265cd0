// Bindings of the host classifiers (models/train/classifier.hpp) as underfoot._underfoot.Classifier,
// the engine under the scikit-learn estimators of underfoot/_estimators.py (docs/python.md).
#include <fmt/format.h>
#include <pybind11/stl.h>

#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "common.hpp"
#include "underfoot/io/classifier_file.hpp"
#include "underfoot/io/model_file.hpp"
#include "underfoot/io/shown_text.hpp"
#include "underfoot/models/train/classifier.hpp"
#include "underfoot/pipelines/recipe.hpp"

namespace underfoot::python {
namespace {

using models::train::Classifier;

/// A classifier made from a model-table text and fitted, saved and loaded from Python.
class PyClassifier {
 public:
  /// `model_table`: the text of a recipe's [model] table (pipelines::ParseModelTable), which is
  /// what the Python estimators write from their parameters; `name` is used in error messages.
  PyClassifier(const std::string& model_table, const std::string& name)
      : c_(models::train::MakeClassifier(pipelines::ParseModelTable(model_table, name))) {}
  explicit PyClassifier(std::unique_ptr<Classifier> c) : c_(std::move(c)) {}

  void Fit(const DoubleArray& X, const Array<std::int32_t>& y, std::size_t num_classes) {
    const MatrixView x = Matrix(X, "X");
    const auto labels = Vector(y, "y");
    if (labels.size() != x.rows)
      throw py::value_error(fmt::format("y has {} labels, X has {} rows", labels.size(), x.rows));
    py::gil_scoped_release release;
    c_->Fit(x.data, x.rows, x.cols, labels, num_classes);
  }

  py::array_t<double> PredictProba(const DoubleArray& X) const {
    const MatrixView x = CheckedRows(X);
    const std::size_t k = c_->NumClasses();
    std::vector<double> out(x.rows * k);
    {
      py::gil_scoped_release release;
      for (std::size_t r = 0; r < x.rows; ++r) c_->PredictProba(x.Row(r), std::span<double>(out).subspan(r * k, k));
    }
    return ToNumpy(std::move(out), {static_cast<py::ssize_t>(x.rows), static_cast<py::ssize_t>(k)});
  }

  py::array_t<std::int32_t> Predict(const DoubleArray& X) const {
    const MatrixView x = CheckedRows(X);
    std::vector<std::int32_t> out(x.rows);
    {
      py::gil_scoped_release release;
      std::vector<double> p(c_->NumClasses());
      for (std::size_t r = 0; r < x.rows; ++r) out[r] = c_->PredictProba(x.Row(r), p);
    }
    return ToNumpy(std::move(out));
  }

  /// One row (1-D array of Dim() values) -> its label: the low-overhead path for live use.
  std::int32_t PredictOne(const DoubleArray& x) const {
    const auto v = Vector(x, "x");
    return c_->Predict(v);
  }

  [[nodiscard]] std::string ToJson() const {
    if (c_->Dim() == 0) throw std::logic_error("the classifier is not fitted");
    return c_->ToJson().dump();
  }
  static PyClassifier FromJson(const std::string& text) {
    nlohmann::json j;
    try {
      j = nlohmann::json::parse(text);
    } catch (const nlohmann::json::exception& e) {
      throw py::value_error(fmt::format("classifier JSON: {}", e.what()));
    }
    return PyClassifier(models::train::ClassifierFromJson(j));
  }
  /// Writes the model file with `class_names` / `feature_names` (None: the names this object
  /// holds, from load or set; an empty list: none).
  void Save(const std::string& path, const std::optional<std::vector<std::string>>& class_names,
            const std::optional<std::vector<std::string>>& feature_names) const {
    io::ClassifierNames names = names_;
    if (class_names) names.classes = *class_names;
    if (feature_names) names.features = *feature_names;
    const py::gil_scoped_release release;
    io::SaveClassifier(path, *c_, names);
  }
  static PyClassifier Load(const std::string& path) {
    io::NamedClassifier loaded;
    {
      const py::gil_scoped_release release;
      loaded = io::LoadNamedClassifier(path);
    }
    PyClassifier c(std::move(loaded.classifier));
    c.names_ = std::move(loaded.names);
    return c;
  }

  [[nodiscard]] const Classifier& get() const { return *c_; }
  /// The names a model file kept (empty when it kept none); checked when saved.
  io::ClassifierNames& names() { return names_; }

 private:
  MatrixView CheckedRows(const DoubleArray& X) const {
    if (c_->Dim() == 0) throw std::logic_error("the classifier is not fitted: call fit first");
    const MatrixView x = Matrix(X, "X");
    if (x.cols != c_->Dim()) {
      throw py::value_error(fmt::format("X has {} features, but the classifier was fitted with {}", x.cols, c_->Dim()));
    }
    return x;
  }

  std::unique_ptr<Classifier> c_;
  io::ClassifierNames names_;
};

/// A list of names as Python sees it: None when empty (the file keeps none).
py::object NamesOrNone(const std::vector<std::string>& names) {
  return names.empty() ? py::object(py::none()) : py::object(py::cast(names));
}

}  // namespace

void RegisterModels(py::module_& m) {
  py::class_<PyClassifier>(
      m, "Classifier",
      "A host classifier (random_forest, gaussian_nb, knn, svm, mlp, logistic_regression, decision_tree, "
      "xgboost). Made from the text of a recipe [model] table; the scikit-learn estimators in underfoot "
      "wrap it.")
      .def(py::init<const std::string&, const std::string&>(), py::arg("model_table"), py::arg("name") = "model")
      .def("fit", &PyClassifier::Fit, py::arg("X"), py::arg("y"), py::arg("num_classes"),
           "Fit on X (rows x features, float64) with labels y in 0..num_classes-1 (int32).")
      .def("predict_proba", &PyClassifier::PredictProba, py::arg("X"), "Class probabilities, rows x num_classes.")
      .def("predict", &PyClassifier::Predict, py::arg("X"),
           "Labels 0..num_classes-1 (int32), the argmax of predict_proba.")
      .def("predict_one", &PyClassifier::PredictOne, py::arg("x"), "The label of one row (a 1-D array).")
      .def_property_readonly("kind", [](const PyClassifier& c) { return std::string(c.get().Kind()); })
      .def_property_readonly("dim", [](const PyClassifier& c) { return c.get().Dim(); })
      .def_property_readonly("num_classes", [](const PyClassifier& c) { return c.get().NumClasses(); })
      .def_property_readonly("feature_importances",
                             [](const PyClassifier& c) { return ToNumpy(c.get().FeatureImportances()); })
      .def_property_readonly(
          "params",
          [](const PyClassifier& c) { return ToPython(c.get().ToJson().value("params", nlohmann::json::object())); },
          "The fitted model's parameters as the model file stores them.")
      .def("to_json", &PyClassifier::ToJson,
           "The fitted model as the payload of a 'classifier' model file (JSON text).")
      .def_static("from_json", &PyClassifier::FromJson, py::arg("text"))
      .def(
          "save", &PyClassifier::Save, py::arg("path"), py::arg("class_names") = py::none(),
          py::arg("feature_names") = py::none(),
          "Write a model file of kind 'classifier' (the CLI reads it too), keeping class_names (one per class, class 0 "
          "first) and feature_names (one per feature) when given; None keeps the names this object holds (class_names "
          "/ "
          "feature_names properties), [] keeps none. Names are checked as the loader checks them (raises "
          "underfoot.ModelFileError naming the file: wrong count, a name twice, or a name with '/', '..', control "
          "characters or more than 128 bytes).")
      .def_static("load", &PyClassifier::Load, py::arg("path"),
                  "Read a model file of kind 'classifier' (written by save or the CLI); the names it keeps are in "
                  "class_names / feature_names.")
      .def_property(
          "class_names", [](PyClassifier& c) { return NamesOrNone(c.names().classes); },
          [](PyClassifier& c, const std::optional<std::vector<std::string>>& v) {
            c.names().classes = v.value_or(std::vector<std::string>{});
          },
          "The class names the model file keeps (None: none); written by save.")
      .def_property(
          "feature_names", [](PyClassifier& c) { return NamesOrNone(c.names().features); },
          [](PyClassifier& c, const std::optional<std::vector<std::string>>& v) {
            c.names().features = v.value_or(std::vector<std::string>{});
          },
          "The feature names the model file keeps (None: none); written by save.")
      .def(py::pickle([](const PyClassifier& c) { return c.ToJson(); },
                      [](const std::string& text) { return PyClassifier::FromJson(text); }));

  m.def(
      "model_file_kind",
      [](const std::string& path) {
        std::string kind;
        {
          const py::gil_scoped_release release;
          kind = io::ReadModelFileKind(path);
        }
        return io::ShownText(kind);  // the header's bytes, printable (a damaged header may hold anything)
      },
      py::arg("path"),
      "The kind written in an underfoot model file's header ('classifier', 'recipe_model', 'foot_force', ...); raises "
      "underfoot.ModelFileError when the file is not a model file.");

  m.def(
      "model_params",
      [](const std::string& model_table, const std::string& name) {
        return ToPython(models::train::ModelSpecParams(pipelines::ParseModelTable(model_table, name)));
      },
      py::arg("model_table"), py::arg("name") = "model",
      "The parameters a [model] table's text gives, defaults filled in, as a fitted model stores them (raises "
      "underfoot.RecipeError naming the key that is unknown or out of range).");

  py::list kinds;
  for (const std::string_view kind : models::train::kClassifierKinds) kinds.append(std::string(kind));
  m.attr("classifier_kinds") = py::tuple(kinds);
}

}  // namespace underfoot::python
