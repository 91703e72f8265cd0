// The extension module underfoot._underfoot (docs/python.md). C++ exceptions become Python ones
// with the same message: std::invalid_argument -> ValueError, std::logic_error -> RuntimeError
// (pybind11's defaults), io::ModelFileError -> underfoot.ModelFileError, pipelines::RecipeError ->
// underfoot.RecipeError (both subclasses of ValueError, since they mean bad input).
#include <pybind11/pybind11.h>

#include "common.hpp"
#include "underfoot/io/model_file.hpp"
#include "underfoot/pipelines/recipe.hpp"

PYBIND11_MODULE(_underfoot, m) {
  namespace py = pybind11;
  m.doc() = "Underfoot: terrain and surface recognition from a robot's body signals (C++ core).";
  py::register_exception<underfoot::io::ModelFileError>(m, "ModelFileError", PyExc_ValueError);
  py::register_exception<underfoot::pipelines::RecipeError>(m, "RecipeError", PyExc_ValueError);
  underfoot::python::RegisterModels(m);
  underfoot::python::RegisterDescriptors(m);
  underfoot::python::RegisterSimulators(m);
  underfoot::python::RegisterFilters(m);
  underfoot::python::RegisterRecipes(m);
  underfoot::python::RegisterEvaluation(m);
}
