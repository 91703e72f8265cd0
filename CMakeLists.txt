cmake_minimum_required(VERSION 3.25)
project(underfoot VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(UNDERFOOT_WERROR "Treat warnings as errors" OFF)
option(UNDERFOOT_HOST "Build the host layers (io, eval, pipelines, CLI, tests)" ON)
option(UNDERFOOT_FIRMWARE "Build the microcontroller firmware example (cross builds)" OFF)
option(UNDERFOOT_BENCH "Build the Google Benchmark suite" ON)
option(UNDERFOOT_FUZZ "Build the libFuzzer targets in fuzz/ (clang; preset fuzz, scripts/fuzz.sh)" OFF)
option(UNDERFOOT_PYTHON "Build the Python package (bindings/python: pybind11, /usr/bin/python3)" ON)
option(UNDERFOOT_ROS "Build the ROS 1 parts (bags as recordings, `underfoot ros`; docs/ros.md) when Debian's roscpp is found" ON)

include(cmake/warnings.cmake)

# Numeric code never reads errno after a maths call: let sqrt be one instruction (no errno branch).
# No contraction of a*b + c into FMA: the SIMD clones (AVX2 has FMA, the baseline has not) and the
# microcontroller must round alike, so a model gives the same numbers on every machine.
add_compile_options(-fno-math-errno -ffp-contract=off)

# ---- Heap-free layers: core, features, models (inference). Header-only; built for host and MCU.
add_library(underfoot_core INTERFACE)
# Each layer's headers live in its folder (src/<layer>/include/underfoot/<layer>/) and reach only
# the targets that link that layer: a lower layer that includes a higher one does not compile.
target_include_directories(underfoot_core INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/src/core/include)
target_compile_features(underfoot_core INTERFACE cxx_std_20)

add_library(underfoot_features INTERFACE)
target_link_libraries(underfoot_features INTERFACE underfoot_core)
target_include_directories(underfoot_features INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/src/features/include)

add_library(underfoot_models INTERFACE)
target_link_libraries(underfoot_models INTERFACE underfoot_core)
target_include_directories(underfoot_models INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/src/models/include)

# Proves the heap-free headers compile without exceptions and RTTI (also done by the MCU build).
add_library(underfoot_embedded_check STATIC src/embedded_check.cpp)
target_link_libraries(underfoot_embedded_check PRIVATE underfoot_features underfoot_models underfoot_warnings)
target_compile_options(underfoot_embedded_check PRIVATE -fno-exceptions -fno-rtti)

if(UNDERFOOT_FIRMWARE)
  add_subdirectory(firmware)
endif()

if(NOT UNDERFOOT_HOST)
  return()
endif()

# The host libraries are linked into the Python extension too: position-independent code.
if(UNDERFOOT_PYTHON)
  set(CMAKE_POSITION_INDEPENDENT_CODE ON)
endif()

find_package(fmt REQUIRED)
find_package(nlohmann_json 3.11 REQUIRED)
find_package(CLI11 REQUIRED)

find_package(Threads REQUIRED)
find_package(tomlplusplus 3 REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)

# libsvm (Debian libsvm-dev) ships neither a CMake config nor a pkg-config file: find the header
# and the library. An imported target's include directory is a system one (no warnings from it).
find_path(LIBSVM_INCLUDE_DIR NAMES libsvm/svm.h REQUIRED)
find_library(LIBSVM_LIBRARY NAMES svm REQUIRED)
add_library(underfoot_libsvm UNKNOWN IMPORTED)
set_target_properties(underfoot_libsvm PROPERTIES IMPORTED_LOCATION "${LIBSVM_LIBRARY}"
  INTERFACE_INCLUDE_DIRECTORIES "${LIBSVM_INCLUDE_DIR}")
# libxgboost (Debian libxgboost-dev 1.7) likewise: its C API header and library.
find_path(XGBOOST_INCLUDE_DIR NAMES xgboost/c_api.h REQUIRED)
find_library(XGBOOST_LIBRARY NAMES xgboost REQUIRED)
add_library(underfoot_xgboost UNKNOWN IMPORTED)
set_target_properties(underfoot_xgboost PROPERTIES IMPORTED_LOCATION "${XGBOOST_LIBRARY}"
  INTERFACE_INCLUDE_DIRECTORIES "${XGBOOST_INCLUDE_DIR}")

# ---- Host layers
add_library(underfoot_models_train STATIC
  src/models/knn_train.cpp
  src/models/knn_filter_build.cpp
  src/models/fit_input.cpp
  src/models/class_map.cpp
  src/models/random_forest_train.cpp
  src/models/gaussian_nb_train.cpp
  src/models/svm_train.cpp
  src/models/svm_mcu_build.cpp
  src/models/mlp_train.cpp
  src/models/logistic_regression_train.cpp
  src/models/decision_tree_train.cpp
  src/models/xgboost_train.cpp
  src/models/xgboost_model_check.cpp
  src/models/gaussian_mixture.cpp
  src/models/compact_forest_build.cpp
  src/models/fast_forest_build.cpp
  src/models/forest_code.cpp
  src/models/classifier.cpp
  src/models/unknown_detector.cpp)
target_link_libraries(underfoot_models_train PUBLIC underfoot_models nlohmann_json::nlohmann_json
  PRIVATE fmt::fmt Threads::Threads underfoot_libsvm underfoot_xgboost Eigen3::Eigen underfoot_warnings)

add_library(underfoot_sim STATIC src/sim/foot_force_sim.cpp src/sim/impact_pad_sim.cpp src/sim/omni_wheel_sim.cpp src/sim/skin_slide_sim.cpp)
target_link_libraries(underfoot_sim PUBLIC underfoot_core PRIVATE underfoot_warnings)
target_include_directories(underfoot_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src/sim/include)

# Impact-pad pre-processing, segmentation and features (host side; spectra through Debian's
# KissFFT, float).
find_package(PkgConfig REQUIRED)
pkg_check_modules(KISSFFT REQUIRED IMPORTED_TARGET kissfft-float)
add_library(underfoot_impact_pad STATIC src/features/impact_pad_features.cpp src/features/impact_pad_stream.cpp)
target_link_libraries(underfoot_impact_pad PUBLIC underfoot_features underfoot_core PRIVATE PkgConfig::KISSFFT fmt::fmt underfoot_warnings)

# ROS 1 (Debian 12: roscpp and rosbag 1.15, docs/ros.md): optional. Found, the io layer reads bags
# as recordings and the CLI has `underfoot ros`; not found, both say so when asked and nothing else
# changes.
set(UNDERFOOT_HAVE_ROS OFF)
if(UNDERFOOT_ROS)
  pkg_check_modules(ROSCPP IMPORTED_TARGET roscpp)
  find_library(ROSBAG_STORAGE_LIBRARY NAMES rosbag_storage)
  find_library(ROSLZ4_LIBRARY NAMES roslz4)
  find_library(ROS_CONSOLE_BRIDGE_LIBRARY NAMES console_bridge)
  find_path(ROS_SENSOR_MSGS_INCLUDE_DIR NAMES sensor_msgs/Imu.h)
  find_path(ROS_GEOMETRY_MSGS_INCLUDE_DIR NAMES geometry_msgs/WrenchStamped.h)
  # rosbag/bag.h includes pluginlib and class_loader, which (with what they include) Debian
  # installs one folder deeper, as /usr/include/<package>/<package>/.
  set(_ros_nested_includes "")
  foreach(pkg pluginlib class_loader ament_index_cpp rcpputils rcutils)
    find_path(ROS_${pkg}_INCLUDE_DIR NAMES ${pkg} PATH_SUFFIXES ${pkg} NO_CACHE)
    if(NOT ROS_${pkg}_INCLUDE_DIR OR ROS_${pkg}_INCLUDE_DIR STREQUAL "/usr/include")
      list(APPEND _ros_missing_nested ${pkg})
    else()
      list(APPEND _ros_nested_includes ${ROS_${pkg}_INCLUDE_DIR})
    endif()
  endforeach()
  find_file(ROS_GENCPP NAMES gen_cpp.py PATHS /usr/lib/gencpp NO_DEFAULT_PATH)
  find_path(ROS_STD_MSGS_DIR NAMES Header.msg PATHS /usr/share/std_msgs/msg NO_DEFAULT_PATH)
  set(_ros_missing "")
  foreach(v ROSCPP_FOUND ROSBAG_STORAGE_LIBRARY ROSLZ4_LIBRARY ROS_CONSOLE_BRIDGE_LIBRARY ROS_SENSOR_MSGS_INCLUDE_DIR ROS_GEOMETRY_MSGS_INCLUDE_DIR
      ROS_GENCPP ROS_STD_MSGS_DIR)
    if(NOT ${v})
      list(APPEND _ros_missing ${v})
    endif()
  endforeach()
  list(APPEND _ros_missing ${_ros_missing_nested})
  if(_ros_missing)
    message(STATUS "ROS parts skipped (not found: ${_ros_missing}); scripts/install_deps.sh installs them")
  else()
    set(UNDERFOOT_HAVE_ROS ON)
    message(STATUS "ROS parts: built (roscpp ${ROSCPP_VERSION})")
    add_library(ros1_client_libs INTERFACE)
    target_link_libraries(ros1_client_libs INTERFACE PkgConfig::ROSCPP ${ROSBAG_STORAGE_LIBRARY} ${ROSLZ4_LIBRARY}
      ${ROS_CONSOLE_BRIDGE_LIBRARY})
    target_include_directories(ros1_client_libs SYSTEM INTERFACE ${_ros_nested_includes})
    # The project's message (msg/Terrain.msg) through gencpp, as catkin would generate it.
    set(_ros_gen ${CMAKE_CURRENT_BINARY_DIR}/ros_gen)
    add_custom_command(OUTPUT ${_ros_gen}/underfoot/Terrain.h
      COMMAND /usr/bin/python3 ${ROS_GENCPP} ${CMAKE_CURRENT_SOURCE_DIR}/msg/Terrain.msg -p underfoot
        -o ${_ros_gen}/underfoot -e /usr/share/gencpp -I underfoot:${CMAKE_CURRENT_SOURCE_DIR}/msg
        -I std_msgs:${ROS_STD_MSGS_DIR}
      DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/msg/Terrain.msg
      COMMENT "gencpp: msg/Terrain.msg")
    add_custom_target(ros1_terrain_msg_gen DEPENDS ${_ros_gen}/underfoot/Terrain.h)
    add_library(ros1_terrain_msg INTERFACE)
    add_dependencies(ros1_terrain_msg ros1_terrain_msg_gen)
    target_include_directories(ros1_terrain_msg SYSTEM INTERFACE ${_ros_gen})
  endif()
endif()

add_library(underfoot_io STATIC
  src/io/crc32.cpp
  src/io/foot_force_csv.cpp
  src/io/impact_pad_csv.cpp
  src/io/wheel_energy_csv.cpp
  src/io/numeric_csv.cpp
  src/io/shown_text.cpp
  src/io/model_file.cpp
  src/io/byte_source.cpp
  src/io/line_outlet.cpp
  src/io/output_file.cpp
  src/io/names.cpp
  src/io/classifier_file.cpp
  src/io/input_file.cpp)
target_link_libraries(underfoot_io PUBLIC underfoot_models_train underfoot_features nlohmann_json::nlohmann_json fmt::fmt
  PRIVATE underfoot_warnings)
if(UNDERFOOT_HAVE_ROS)
  target_sources(underfoot_io PRIVATE src/io/ros_bag.cpp)
  target_link_libraries(underfoot_io PUBLIC ros1_client_libs)
else()
  target_sources(underfoot_io PRIVATE src/io/ros_bag_absent.cpp)
endif()
target_include_directories(underfoot_io PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src/io/include)

add_library(underfoot_eval STATIC
  src/eval/metrics.cpp
  src/eval/foot_force_eval.cpp
  src/eval/folds.cpp
  src/eval/svg.cpp
  src/eval/html_report.cpp
  src/eval/svm_grid_search.cpp)
target_link_libraries(underfoot_eval PUBLIC underfoot_models_train underfoot_io fmt::fmt PRIVATE underfoot_warnings)
target_include_directories(underfoot_eval PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src/eval/include)

# The shipped recipes, built into the binary (method.hpp: BuiltInRecipes).
file(GLOB UNDERFOOT_RECIPES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/recipes/*.toml")
set(UNDERFOOT_BUILTIN_RECIPES "${CMAKE_CURRENT_BINARY_DIR}/generated/builtin_recipes.cpp")
add_custom_command(OUTPUT "${UNDERFOOT_BUILTIN_RECIPES}"
  COMMAND ${CMAKE_COMMAND} -DRECIPE_DIR=${CMAKE_CURRENT_SOURCE_DIR}/recipes -DOUT=${UNDERFOOT_BUILTIN_RECIPES}
          -P ${CMAKE_CURRENT_SOURCE_DIR}/cmake/embed_recipes.cmake
  DEPENDS ${UNDERFOOT_RECIPES} ${CMAKE_CURRENT_SOURCE_DIR}/cmake/embed_recipes.cmake
  COMMENT "Embedding recipes/*.toml" VERBATIM)

add_library(underfoot_pipelines STATIC
  "${UNDERFOOT_BUILTIN_RECIPES}"
  src/pipelines/method_recipe.cpp
  src/pipelines/method_foot_force.cpp
  src/pipelines/method_impact_pad.cpp
  src/pipelines/method_skin_vibration.cpp
  src/pipelines/method_wheel_energy.cpp
  src/pipelines/foot_force.cpp
  src/pipelines/expression.cpp
  src/pipelines/recipe.cpp
  src/pipelines/recipe_data.cpp
  src/pipelines/recipe_features.cpp
  src/pipelines/recipe_eval.cpp
  src/pipelines/recipe_open_set.cpp
  src/pipelines/recipe_learn.cpp
  src/pipelines/recipe_report.cpp
  src/pipelines/recipe_model.cpp
  src/pipelines/recipe_predict_report.cpp
  src/pipelines/recipe_live.cpp
  src/pipelines/recipe_front_end_spec.cpp
  src/pipelines/impact_pad.cpp
  src/pipelines/impact_pad_model.cpp
  src/pipelines/impact_pad_report.cpp
  src/pipelines/wheel_energy_core.cpp
  src/pipelines/wheel_energy.cpp
  src/pipelines/wheel_energy_model.cpp
  src/pipelines/wheel_energy_report.cpp
  src/pipelines/wheel_energy_borealtc.cpp
  src/pipelines/skin_vibration.cpp
  src/pipelines/skin_vibration_hapmat.cpp
  src/pipelines/skin_vibration_report.cpp
  src/pipelines/mcu_export.cpp
  src/pipelines/toml_reader.cpp)
target_link_libraries(underfoot_pipelines PUBLIC underfoot_eval underfoot_io underfoot_sim underfoot_features underfoot_impact_pad
  underfoot_models_train PRIVATE tomlplusplus::tomlplusplus Eigen3::Eigen Threads::Threads underfoot_warnings)
target_include_directories(underfoot_pipelines PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src/pipelines/include)

add_executable(underfoot src/cli/main.cpp src/cli/command.cpp src/cli/foot_force_cli.cpp src/cli/simulate.cpp src/cli/train.cpp
  src/cli/evaluate.cpp src/cli/predict.cpp src/cli/learn.cpp src/cli/stream.cpp src/cli/seal.cpp src/cli/export.cpp src/cli/demo.cpp src/cli/stream_service.cpp src/cli/live_learning.cpp
  src/cli/wheel_energy_cli.cpp src/cli/recipes.cpp src/cli/ros.cpp)
target_link_libraries(underfoot PRIVATE underfoot_pipelines CLI11::CLI11 fmt::fmt underfoot_warnings)
if(UNDERFOOT_HAVE_ROS)
  find_library(ROS_TOPIC_TOOLS_LIBRARY NAMES topic_tools REQUIRED)
  target_sources(underfoot PRIVATE src/cli/ros_node.cpp)
  # GCC 12 at -O3 reports a false -Wrestrict inside roscpp's SubscribeOptions (a std::string
  # assigned a literal, inlined into NodeHandle::subscribe; GCC bug 105329): this file only.
  set_source_files_properties(src/cli/ros_node.cpp PROPERTIES COMPILE_OPTIONS -Wno-restrict)
  target_link_libraries(underfoot PRIVATE ros1_terrain_msg ${ROS_TOPIC_TOOLS_LIBRARY})
  target_compile_definitions(underfoot PRIVATE UNDERFOOT_HAVE_ROS=1)
else()
  target_compile_definitions(underfoot PRIVATE UNDERFOOT_HAVE_ROS=0)
endif()
target_compile_definitions(underfoot PRIVATE UNDERFOOT_VERSION="${PROJECT_VERSION}")

include(CTest)
if(BUILD_TESTING)
  add_subdirectory(tests)
endif()
if(UNDERFOOT_BENCH)
  add_subdirectory(bench)
endif()
if(UNDERFOOT_FUZZ)
  add_subdirectory(fuzz)
endif()
if(UNDERFOOT_PYTHON)
  add_subdirectory(bindings/python)
endif()
