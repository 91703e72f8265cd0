// The extension module underfoot._underfoot (docs/python.md). C++ exceptions become Python ones
// with the same message: std::invalid_argument -> ValueError, std::logic_error -> RuntimeError
// (pybind11's defaults), io::ModelFileError -> underfoot.ModelFileError, pipelines::RecipeError ->
// underfoot.RecipeError (both subclasses of ValueError, since they mean bad input),
// io::OutputFileError -> underfoot.OutputFileError (a subclass of OSError: a file could not be
// written, or would replace an input). __version__ is the CMake project version, as `underfoot
// --version` prints it (UNDERFOOT_VERSION, set in bindings/python/CMakeLists.txt).
#include <pybind11/pybind11.h>

#include "common.hpp"
#include "underfoot/io/model_file.hpp"
#include "underfoot/io/output_file.hpp"
#include "underfoot/pipelines/recipe.hpp"

PYBIND11_MODULE(_underfoot, m) {
  namespace py = pybind11;
  m.doc() = "Underfoot: terrain and surface recognition from a robot's body signals (C++ core).";
  py::register_exception<underfoot::io::ModelFileError>(m, "ModelFileError", PyExc_ValueError);
  py::register_exception<underfoot::pipelines::RecipeError>(m, "RecipeError", PyExc_ValueError);
  py::register_exception<underfoot::io::OutputFileError>(m, "OutputFileError", PyExc_OSError);
  m.attr("__version__") = UNDERFOOT_VERSION;
  underfoot::python::RegisterModels(m);
  underfoot::python::RegisterDescriptors(m);
  underfoot::python::RegisterSimulators(m);
  underfoot::python::RegisterFilters(m);
  underfoot::python::RegisterRecipes(m);
  underfoot::python::RegisterRecipeModels(m);
  underfoot::python::RegisterEvaluation(m);
}
