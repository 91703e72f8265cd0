#pragma once
// Shared helpers of the Python bindings (docs/python.md): numpy arrays in and out.
//
// Inputs are taken as py::array_t<T, c_style | forcecast>: a C-contiguous array of the right dtype
// is used in place (no copy); anything else (a list, float32, a transposed view) is converted once
// by numpy. Outputs are numpy arrays that own the std::vector they were computed in (no copy).
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <atomic>
#include <cstddef>
#include <exception>
#include <functional>
#include <nlohmann/json.hpp>
#include <span>
#include <string>
#include <utility>
#include <vector>

namespace underfoot::pipelines {
struct Recipe;
}  // namespace underfoot::pipelines

namespace underfoot::python {

namespace py = pybind11;

template <class T>
using Array = py::array_t<T, py::array::c_style | py::array::forcecast>;
using DoubleArray = Array<double>;

/// A read-only row-major matrix view of a 2-D array; throws ValueError naming `name` otherwise.
struct MatrixView {
  std::span<const double> data;
  std::size_t rows = 0;
  std::size_t cols = 0;
  [[nodiscard]] std::span<const double> Row(std::size_t r) const { return data.subspan(r * cols, cols); }
};

inline MatrixView Matrix(const DoubleArray& a, const char* name) {
  if (a.ndim() != 2)
    throw py::value_error(std::string(name) + ": expected a 2-D array (rows x features), got " +
                          std::to_string(a.ndim()) + "-D");
  const auto rows = static_cast<std::size_t>(a.shape(0));
  const auto cols = static_cast<std::size_t>(a.shape(1));
  return {std::span<const double>(a.data(), rows * cols), rows, cols};
}

template <class T>
std::span<const T> Vector(const Array<T>& a, const char* name) {
  if (a.ndim() != 1)
    throw py::value_error(std::string(name) + ": expected a 1-D array, got " + std::to_string(a.ndim()) + "-D");
  return {a.data(), static_cast<std::size_t>(a.shape(0))};
}

/// A numpy array of `shape` that takes over `values` (values.size() == product of shape).
template <class T>
py::array_t<T> ToNumpy(std::vector<T>&& values, std::vector<py::ssize_t> shape) {
  auto* owned = new std::vector<T>(std::move(values));
  py::capsule free_when_done(owned, [](void* p) { delete static_cast<std::vector<T>*>(p); });
  std::vector<py::ssize_t> strides(shape.size());
  py::ssize_t step = sizeof(T);
  for (std::size_t i = shape.size(); i-- > 0;) {
    strides[i] = step;
    step *= shape[i];
  }
  return py::array_t<T>(shape, strides, owned->data(), free_when_done);
}

template <class T>
py::array_t<T> ToNumpy(std::vector<T>&& values) {
  const auto n = static_cast<py::ssize_t>(values.size());
  return ToNumpy(std::move(values), {n});
}

/// A JSON value as a Python object (dict, list, int, float, str, bool, None), e.g. a result the
/// CLI writes with --json, so Python sees the same structure.
py::object ToPython(const nlohmann::json& j);

/// A JSON value as the Python object json.loads gives for its text (NaN and infinities become None,
/// as in the CLI's --json file), so that the dicts equal the CLI's JSON read back (key order kept).
py::object FromJson(const nlohmann::json& j);
py::object FromJson(const nlohmann::ordered_json& j);
/// json.loads(text).
py::object JsonLoads(const std::string& text);

/// A recipe's summary as underfoot.recipes.load_recipe returns it (recipes.cpp).
py::dict RecipeSummary(const pipelines::Recipe& r);

using ProgressFn = std::function<void(const std::string&, std::size_t, std::size_t)>;

/// A Python progress callable for the C++ progress functions: called as progress(stage, done,
/// total) with the GIL held, from whichever thread reports. An exception it raises must not cross
/// the C++ worker threads (ParallelFor): it is kept, later reports are skipped, and Raise() raises
/// it again once the C++ call has returned (the work itself runs to its end).
class ProgressRelay {
 public:
  explicit ProgressRelay(const py::object& progress) {
    if (progress.is_none()) return;
    if (!PyCallable_Check(progress.ptr()))
      throw py::type_error("progress: expected a callable progress(stage, done, total) or None");
    fn_ = progress.ptr();  // the caller's argument keeps it alive for the call
  }
  ProgressRelay(const ProgressRelay&) = delete;
  ProgressRelay& operator=(const ProgressRelay&) = delete;

  [[nodiscard]] ProgressFn Fn() {
    if (fn_ == nullptr) return {};
    return [this](const std::string& stage, std::size_t done, std::size_t total) {
      if (failed_) return;
      const py::gil_scoped_acquire gil;
      if (failed_) return;
      try {
        const py::handle callable(fn_);
        callable(stage, done, total);
      } catch (const py::error_already_set&) {
        error_ = std::current_exception();
        failed_ = true;
      }
    };
  }
  /// Call with the GIL held, after the C++ work.
  void Raise() const {
    if (error_) std::rethrow_exception(error_);
  }

 private:
  PyObject* fn_ = nullptr;
  std::atomic<bool> failed_{false};
  std::exception_ptr error_;  // written under the GIL
};

void RegisterModels(py::module_& m);
void RegisterDescriptors(py::module_& m);
void RegisterSimulators(py::module_& m);
void RegisterFilters(py::module_& m);
void RegisterRecipes(py::module_& m);
void RegisterRecipeModels(py::module_& m);
void RegisterEvaluation(py::module_& m);

}  // namespace underfoot::python
