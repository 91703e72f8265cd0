find_package(GTest REQUIRED)
include(GoogleTest)

# Unit and integration tests, one binary per layer, each linking only its layer's library (and so,
# through it, the layers below): a test of a lower layer cannot reach a higher one, so a header or
# a symbol that leaks upwards fails to build (docs/architecture.md, Layers; scripts/check_layers.py
# checks the include lines). The simulators are every layer's test data. The zero-allocation guard
# is its own binary because it replaces the global operator new.
function(underfoot_layer_tests layer)
  cmake_parse_arguments(ARG "" "" "LINK;SOURCES" ${ARGN})
  set(target underfoot_tests_${layer})
  add_executable(${target} ${ARG_SOURCES})
  target_link_libraries(${target} PRIVATE ${ARG_LINK} GTest::gtest GTest::gtest_main nlohmann_json::nlohmann_json fmt::fmt
    underfoot_warnings)
  target_compile_definitions(${target} PRIVATE UNDERFOOT_FIXTURE_DIR="${CMAKE_SOURCE_DIR}/tests/fixtures")
  target_include_directories(${target} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})  # support/fixture.hpp
  gtest_discover_tests(${target} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endfunction()

underfoot_layer_tests(core LINK underfoot_core SOURCES
  core/sliding_window_stats_test.cpp
  core/stride_segmenter_test.cpp
  core/segmenter_test.cpp
  core/small_matrix_test.cpp
  core/motor_kalman_test.cpp
  core/sample_frames_test.cpp)

underfoot_layer_tests(sim LINK underfoot_sim SOURCES
  sim/foot_force_sim_test.cpp
  sim/impact_pad_sim_test.cpp
  sim/omni_wheel_sim_test.cpp
  sim/skin_slide_sim_test.cpp)

underfoot_layer_tests(features LINK underfoot_features underfoot_impact_pad underfoot_sim SOURCES
  features/energy_coefficient_test.cpp
  features/foot_force_descriptors_test.cpp
  features/foot_force_descriptor_block_test.cpp
  features/stride_features_test.cpp
  features/window_descriptors_test.cpp
  features/impact_pad_features_test.cpp
  features/impact_pad_segmentation_test.cpp
  features/skin_descriptors_test.cpp)

underfoot_layer_tests(models LINK underfoot_models_train underfoot_sim SOURCES
  models/wheel_surface_model_test.cpp
  models/surface_membership_test.cpp
  models/surface_identification_test.cpp
  models/knn_sklearn_parity_test.cpp
  models/descriptor_fusion_test.cpp
  models/knn_vote_test.cpp
  models/random_forest_test.cpp
  models/gaussian_nb_test.cpp
  models/svm_test.cpp
  models/svm_mcu_test.cpp
  models/mlp_test.cpp
  models/logistic_regression_test.cpp
  models/decision_tree_test.cpp
  models/xgboost_test.cpp
  models/gaussian_mixture_test.cpp
  models/temporal_smoothing_test.cpp
  models/compact_forest_test.cpp
  models/fast_forest_test.cpp
  models/forest_code_test.cpp
  models/knn_filter_test.cpp
  models/model_registry_test.cpp
  models/class_map_test.cpp
  models/unknown_detector_test.cpp)
# forest_code_test compiles the code train::ForestCode writes for its fixture's forests.
add_executable(underfoot_forest_code_gen models/forest_code_gen.cpp)
target_link_libraries(underfoot_forest_code_gen PRIVATE underfoot_models_train underfoot_warnings)
target_include_directories(underfoot_forest_code_gen PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
add_custom_command(OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/forest_code_fixture_generated.hpp
  COMMAND underfoot_forest_code_gen ${CMAKE_CURRENT_BINARY_DIR}/forest_code_fixture_generated.hpp
  DEPENDS underfoot_forest_code_gen COMMENT "forest code of the forest_code_test fixture")
target_sources(underfoot_tests_models PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/forest_code_fixture_generated.hpp)
target_include_directories(underfoot_tests_models PRIVATE ${CMAKE_CURRENT_BINARY_DIR})

underfoot_layer_tests(io LINK underfoot_io underfoot_sim SOURCES
  io/model_file_test.cpp
  io/foot_force_csv_test.cpp
  io/impact_pad_csv_test.cpp
  io/wheel_energy_csv_test.cpp
  io/numeric_csv_test.cpp
  io/output_file_test.cpp
  io/names_test.cpp
  io/input_file_test.cpp
  io/classifier_contract_test.cpp)
if(UNDERFOOT_HAVE_ROS)
  target_sources(underfoot_tests_io PRIVATE io/ros_bag_test.cpp)
endif()

underfoot_layer_tests(eval LINK underfoot_eval underfoot_sim SOURCES
  eval/metrics_test.cpp
  eval/foot_force_eval_test.cpp
  eval/parallel_test.cpp
  eval/folds_test.cpp
  eval/svm_grid_search_test.cpp)

underfoot_layer_tests(pipelines LINK underfoot_pipelines SOURCES
  pipelines/skin_vibration_test.cpp
  pipelines/foot_force_test.cpp
  pipelines/impact_pad_stream_test.cpp
  pipelines/wheel_energy_model_test.cpp
  pipelines/wheel_energy_test.cpp
  pipelines/recipe_test.cpp
  pipelines/method_recipe_test.cpp
  pipelines/recipe_detector_models_test.cpp
  pipelines/recipe_data_test.cpp
  pipelines/recipe_eval_test.cpp
  pipelines/recipe_open_set_test.cpp
  pipelines/recipe_runtime_test.cpp
  pipelines/wheel_energy_borealtc_test.cpp
  pipelines/impact_pad_test.cpp
  pipelines/compact_stride_features_test.cpp
  pipelines/mcu_export_test.cpp
  pipelines/model_validation_test.cpp)

add_executable(underfoot_zero_alloc_test pipelines/zero_alloc_test.cpp)
target_link_libraries(underfoot_zero_alloc_test PRIVATE underfoot_pipelines GTest::gtest GTest::gtest_main underfoot_warnings)
gtest_discover_tests(underfoot_zero_alloc_test DISCOVERY_TIMEOUT 60)

# CLI tests: the real binary, driven as a user would (tests/cli/*.sh), a pseudo-terminal stream
# through socat, and the HTML report in headless Chromium.
find_program(UNDERFOOT_PYTHON /usr/bin/python3 NO_DEFAULT_PATH)
add_test(NAME cli.commands COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/cli_test.sh $<TARGET_FILE:underfoot>)
# One check per row of the bad-input policy table (docs/stream.md): text, sequenced text, binary
# frames, UDP input, Unix socket output, signals, start-up refusals.
# Outputs written atomically (the writer killed at every step), file-size limits, outputs that are
# inputs, planted temporary-file symlinks, a full standard output (docs/formats.md, "Outputs").
add_test(NAME cli.output_safety COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/output_safety_test.sh $<TARGET_FILE:underfoot> ${CMAKE_SOURCE_DIR})
# Endless, oversize and missing inputs refused quickly in bounded memory (docs/formats.md, "Bounds").
add_test(NAME cli.input_bounds COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/input_bounds_test.sh $<TARGET_FILE:underfoot>)
set_tests_properties(cli.input_bounds PROPERTIES TIMEOUT 120)
add_test(NAME cli.stream_policy COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/cli/stream_policy_test.py $<TARGET_FILE:underfoot>)
set_tests_properties(cli.stream_policy PROPERTIES TIMEOUT 300)
# The stream against hostile peers and failing outputs (docs/stream.md, rows tested by `hostile`): empty
# and oversize UDP datagrams, a live Unix socket not taken over, SIGHUP, stdout on /dev/full, EPIPE,
# a health file that cannot be written.
add_test(NAME cli.stream_hostile COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/cli/stream_hostile_test.py $<TARGET_FILE:underfoot>)
set_tests_properties(cli.stream_hostile PROPERTIES TIMEOUT 300)
add_test(NAME cli.stream_pty COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/stream_pty_test.sh $<TARGET_FILE:underfoot>)
add_test(NAME cli.report_chromium COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/report_chromium_test.sh
  $<TARGET_FILE:underfoot> ${CMAKE_SOURCE_DIR}/tools/check_report.py)
# Issue 20: recipe names ("../evil"), symlinks out of --data, duplicate columns, clock bounds, CSV/HTML escaping.
add_test(NAME cli.recipe_names COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/recipe_names_test.sh $<TARGET_FILE:underfoot>)
add_test(NAME cli.borealtc COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/borealtc_test.sh $<TARGET_FILE:underfoot> ${CMAKE_SOURCE_DIR})
add_test(NAME cli.borealtc_sklearn_parity COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/parity_test.sh $<TARGET_FILE:underfoot> ${CMAKE_SOURCE_DIR})
set_tests_properties(cli.commands cli.stream_pty cli.report_chromium cli.borealtc cli.borealtc_sklearn_parity PROPERTIES TIMEOUT 600)
# Issue 21: the README's flow (train --recipe, predict on MIXED with its HTML timeline in Chromium,
# stream = predict number for number) and the refusals of predict and the recipe stream.
add_test(NAME cli.recipe_flow COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/recipe_flow_test.sh $<TARGET_FILE:underfoot> ${CMAKE_SOURCE_DIR})
set_tests_properties(cli.recipe_flow PROPERTIES TIMEOUT 600 SKIP_RETURN_CODE 77)
# Strides and contacts ([segments]) through evaluate, train, predict and stream on a simulated walk.
add_test(NAME cli.segments COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/segments_test.sh $<TARGET_FILE:underfoot> ${CMAKE_SOURCE_DIR})
# Exit code 77 from the BorealTC tests: ../shared/data is not beside the clone.
set_tests_properties(cli.borealtc cli.borealtc_sklearn_parity PROPERTIES SKIP_RETURN_CODE 77)
# Exit code 77: a tool the test needs (socat, Chromium) is missing; the script prints why.
set_tests_properties(cli.stream_pty cli.report_chromium PROPERTIES SKIP_RETURN_CODE 77)
# The stream as a long-running service through a socat pty: 10^6 samples in binary frames with bursts,
# 1 % damaged bytes and an unplug/replug, checked against exact health counters (~30 s). Heavy.
add_test(NAME cli.stream_faults COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/stream_fault_test.sh $<TARGET_FILE:underfoot>)
set_tests_properties(cli.stream_faults PROPERTIES TIMEOUT 600 LABELS heavy SKIP_RETURN_CODE 77)
# Recipe models in the stream (docs/stream.md, "Recipe models"): one check per bad-input row with exact
# counters, and the windows of predict on BorealTC runs (~30 s in a Debug build); exit 77 (skip)
# without ../shared/data beside the clone.
add_test(NAME cli.recipe_stream COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/cli/recipe_stream_test.py $<TARGET_FILE:underfoot>
  ${CMAKE_SOURCE_DIR})
# The same as a service under faults: two socat ptys (wheel 6.5 Hz, IMU 100 Hz) fed at full speed in bursts,
# 1 % damaged bytes, the wheel pty unplugged and replugged; exact counters (~30 s in a Debug build);
# exit 77 without socat or ../shared/data.
add_test(NAME cli.recipe_stream_faults COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/recipe_stream_fault_test.sh $<TARGET_FILE:underfoot>
  ${CMAKE_SOURCE_DIR})
set_tests_properties(cli.recipe_stream cli.recipe_stream_faults PROPERTIES TIMEOUT 300 SKIP_RETURN_CODE 77)
# A recipe model's one stream as binary frames (docs/stream.md, "Binary frames for a recipe model"): the
# windows of the same samples as text, and exact counters under garbage, gaps, repeats, late frames and a
# restarted sender (~10 s in a Debug build; simulated walks, no ../shared needed).
add_test(NAME cli.recipe_binary_stream COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/cli/recipe_binary_stream_test.py
  $<TARGET_FILE:underfoot>)
set_tests_properties(cli.recipe_binary_stream PROPERTIES TIMEOUT 300)
# The README's main job: `underfoot demo` writes what it names, its evaluation is `evaluate`'s and its
# stream is `train --recipe foot_force_strides` + `stream -m` on the test walks (~15 s in a Debug build).
add_test(NAME cli.demo COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/demo_test.sh $<TARGET_FILE:underfoot> ${CMAKE_SOURCE_DIR})
set_tests_properties(cli.demo PROPERTIES TIMEOUT 300)

# `underfoot learn` on the simulated walks (docs/open_set.md, "Learning a new terrain"): a surface left out of
# training learned from one walk and recognised on another, streamed, forgotten; the in-place rewrite killed at
# every write step leaves the old or the new model; refusals (~10 s in a Debug build).
add_test(NAME cli.learn COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/learn_test.sh $<TARGET_FILE:underfoot> ${CMAKE_SOURCE_DIR})
set_tests_properties(cli.learn PROPERTIES TIMEOUT 300)
# Learning live: `stream`'s !learn / !forget control lines on the simulated walks (docs/open_set.md,
# "Learning live"): from the start the same model file as `learn --seconds`, then recognised and forgotten.
add_test(NAME cli.live_learn COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/cli/live_learn_test.py
  $<TARGET_FILE:underfoot> ${CMAKE_SOURCE_DIR})
set_tests_properties(cli.live_learn PROPERTIES TIMEOUT 300)
# The open-set study on BorealTC (docs/open_set.md): each terrain in turn never seen, the calibration of the
# unknown score and its AUROC (~30 s in a release build, minutes in Debug: heavy); exit 77 without ../shared/data.
add_test(NAME cli.open_set COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/cli/open_set_test.py $<TARGET_FILE:underfoot>
  ${CMAKE_SOURCE_DIR})
set_tests_properties(cli.open_set PROPERTIES TIMEOUT 900 LABELS heavy SKIP_RETURN_CODE 77)
# ROS 1 end to end (docs/ros.md): bags from BorealTC runs, evaluate on bags = on their CSV twins, the node
# under rosbag play and a roscore restart = underfoot stream window for window (~60 s; a roscore of its
# own on a free port); exit 77 without ../shared/data or ROS.
if(UNDERFOOT_HAVE_ROS)
  add_test(NAME cli.ros COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/cli/ros_test.py $<TARGET_FILE:underfoot>
    ${CMAKE_SOURCE_DIR})
  set_tests_properties(cli.ros PROPERTIES TIMEOUT 600 LABELS heavy SKIP_RETURN_CODE 77 RUN_SERIAL TRUE)
endif()

# Heavy end-to-end runs (the simulated impact-pad protocol): label "heavy", run by the release
# test preset only (CMakePresets.json), since Debug and ASan builds would take many minutes.
add_test(NAME cli.impact_pad COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/impact_pad_test.sh $<TARGET_FILE:underfoot> ${CMAKE_SOURCE_DIR})
set_tests_properties(cli.impact_pad PROPERTIES TIMEOUT 900 LABELS heavy)
# The impact pad's live path: train --quick (the 200-run protocol, ~25 s on 2 cores in an optimised
# build), simulate, stream, garbage lines, damaged models. Heavy for the same reason.
add_test(NAME cli.impact_pad_stream COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/impact_pad_stream_test.sh $<TARGET_FILE:underfoot>)
set_tests_properties(cli.impact_pad_stream PROPERTIES TIMEOUT 600 LABELS heavy)
# The wheel-energy live path: simulate a session, train --quick (8 simulated sweeps, ~30 s in a
# Debug build), stream with identification and a persisted surface database. Heavy.
add_test(NAME cli.wheel_energy_stream COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/wheel_energy_stream_test.sh $<TARGET_FILE:underfoot>)
set_tests_properties(cli.wheel_energy_stream PROPERTIES TIMEOUT 600 LABELS heavy)
# The wheel-energy quick protocol (every study of docs/wheel_energy.md on fewer sessions).
add_test(NAME cli.wheel_energy COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/wheel_energy_test.sh $<TARGET_FILE:underfoot>)
set_tests_properties(cli.wheel_energy PROPERTIES TIMEOUT 900 LABELS heavy)
# The skin-vibration quick protocol (every study of docs/skin_vibration.md with fewer repeats) and
# the HapMat study when ../shared/data is beside the clone.
add_test(NAME cli.skin_vibration COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/skin_vibration_test.sh $<TARGET_FILE:underfoot>)
set_tests_properties(cli.skin_vibration PROPERTIES TIMEOUT 900 LABELS heavy)
