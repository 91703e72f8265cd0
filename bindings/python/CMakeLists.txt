# The Python package `underfoot` (docs/python.md): a pybind11 extension `_underfoot` for the
# system interpreter /usr/bin/python3 (Debian's numpy, scikit-learn, dask), plus the pure-Python
# modules next to it. Built into ${CMAKE_BINARY_DIR}/python/underfoot/, so that
#   PYTHONPATH=build/<preset>/python /usr/bin/python3 -c "import underfoot"
# works from the build tree; `cmake --install <build> --component python` puts the package in
# <prefix>/lib/python3.X/dist-packages, which /usr/bin/python3 searches for the default prefix /usr/local.
set(Python3_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "The interpreter the bindings are built for")
find_package(Python3 3.11 REQUIRED COMPONENTS Interpreter Development.Module)
find_package(pybind11 2.10 CONFIG REQUIRED)

set(UNDERFOOT_PYTHON_DIR ${CMAKE_BINARY_DIR}/python/underfoot)
# NO_EXTRAS: without pybind11's -flto (GCC's LTO linker warns about serial LTRANS jobs, and the
# static libraries are not LTO objects anyway) and without stripping.
pybind11_add_module(_underfoot MODULE NO_EXTRAS
  src/module.cpp
  src/common.cpp
  src/models.cpp
  src/descriptors.cpp
  src/simulators.cpp
  src/filters.cpp
  src/recipes.cpp
  src/recipe_model.cpp
  src/evaluation.cpp)
target_link_libraries(_underfoot PRIVATE underfoot_pipelines fmt::fmt nlohmann_json::nlohmann_json underfoot_warnings)
set_target_properties(_underfoot PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${UNDERFOOT_PYTHON_DIR})
# underfoot.__version__: the project version, as the CLI gets it (`underfoot --version`).
target_compile_definitions(_underfoot PRIVATE UNDERFOOT_VERSION="${PROJECT_VERSION}")

# The pure-Python part, copied next to the extension on every build.
file(GLOB UNDERFOOT_PY_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/underfoot/*.py)
add_custom_target(underfoot_python ALL
  COMMAND ${CMAKE_COMMAND} -E make_directory ${UNDERFOOT_PYTHON_DIR}
  COMMAND ${CMAKE_COMMAND} -E copy_if_different ${UNDERFOOT_PY_SOURCES} ${UNDERFOOT_PYTHON_DIR}
  DEPENDS ${UNDERFOOT_PY_SOURCES} _underfoot
  COMMENT "Python package underfoot in ${UNDERFOOT_PYTHON_DIR}")

set(UNDERFOOT_PYTHON_INSTALL_DIR lib/python${Python3_VERSION_MAJOR}.${Python3_VERSION_MINOR}/dist-packages
  CACHE STRING "Where cmake --install puts the package underfoot, relative to the prefix")
install(DIRECTORY ${UNDERFOOT_PYTHON_DIR} DESTINATION ${UNDERFOOT_PYTHON_INSTALL_DIR} COMPONENT python
  PATTERN "__pycache__" EXCLUDE)

if(BUILD_TESTING)
  # The quick tests in every preset; those marked heavy (real data through every model, Dask) with
  # the other heavy tests, on the release build.
  set(env "PYTHONPATH=${CMAKE_BINARY_DIR}/python;UNDERFOOT_CLI=$<TARGET_FILE:underfoot>;UNDERFOOT_SOURCE_DIR=${CMAKE_SOURCE_DIR}")
  add_test(NAME python.pytest
    COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider --basetemp=${CMAKE_CURRENT_BINARY_DIR}/pytest-tmp -m "not heavy" ${CMAKE_CURRENT_SOURCE_DIR}/tests)
  set_tests_properties(python.pytest PROPERTIES ENVIRONMENT "${env}" TIMEOUT 1800)
  add_test(NAME python.pytest_heavy
    COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider --basetemp=${CMAKE_CURRENT_BINARY_DIR}/pytest-tmp-heavy -m heavy ${CMAKE_CURRENT_SOURCE_DIR}/tests)
  set_tests_properties(python.pytest_heavy PROPERTIES ENVIRONMENT "${env}" TIMEOUT 2400 LABELS heavy)
endif()
