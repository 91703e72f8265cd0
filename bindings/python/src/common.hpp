#pragma once
// Shared helpers of the Python bindings (docs/python.md): numpy arrays in and out.
//
// Inputs are taken as py::array_t<T, c_style | forcecast>: a C-contiguous array of the right dtype
// is used in place (no copy); anything else (a list, float32, a transposed view) is converted once
// by numpy. Outputs are numpy arrays that own the std::vector they were computed in (no copy).
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <nlohmann/json.hpp>

#include <cstddef>
#include <span>
#include <string>
#include <utility>
#include <vector>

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
  if (a.ndim() != 2) throw py::value_error(std::string(name) + ": expected a 2-D array (rows x features), got " + std::to_string(a.ndim()) + "-D");
  const auto rows = static_cast<std::size_t>(a.shape(0));
  const auto cols = static_cast<std::size_t>(a.shape(1));
  return {std::span<const double>(a.data(), rows * cols), rows, cols};
}

template <class T>
std::span<const T> Vector(const Array<T>& a, const char* name) {
  if (a.ndim() != 1) throw py::value_error(std::string(name) + ": expected a 1-D array, got " + std::to_string(a.ndim()) + "-D");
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

void RegisterModels(py::module_& m);
void RegisterDescriptors(py::module_& m);
void RegisterSimulators(py::module_& m);
void RegisterFilters(py::module_& m);
void RegisterRecipes(py::module_& m);
void RegisterEvaluation(py::module_& m);

}  // namespace underfoot::python
