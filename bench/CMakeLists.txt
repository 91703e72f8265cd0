# Benchmarks: the Google Benchmark suite (underfoot_bench) and the peer timed side by side with
# numpy / scikit-learn by bench/compare_foot_force.py (underfoot_bench_peer).
find_package(benchmark REQUIRED)

# Timings are meaningless without optimisation: make sure of at least -O2 in every configuration
# other than the optimised ones (Release uses -O3, RelWithDebInfo -O2).
set(_underfoot_bench_opt $<$<NOT:$<CONFIG:Release,RelWithDebInfo>>:-O2>)
if(NOT CMAKE_BUILD_TYPE MATCHES "^(Release|RelWithDebInfo)$")
  message(STATUS "underfoot bench: CMAKE_BUILD_TYPE='${CMAKE_BUILD_TYPE}', adding -O2 to the benchmarks")
endif()

add_executable(underfoot_bench foot_force_bench.cpp)
target_link_libraries(underfoot_bench PRIVATE
  underfoot_features underfoot_models underfoot_models_train underfoot_warnings benchmark::benchmark)
target_compile_options(underfoot_bench PRIVATE ${_underfoot_bench_opt})

add_executable(underfoot_bench_peer foot_force_peer.cpp)
target_link_libraries(underfoot_bench_peer PRIVATE
  underfoot_features underfoot_models underfoot_models_train underfoot_warnings nlohmann_json::nlohmann_json)
target_compile_options(underfoot_bench_peer PRIVATE ${_underfoot_bench_opt})

# Random forest against scikit-learn's RandomForestClassifier: a synthetic K-fold problem
# (bench/forest_vs_sklearn.py) and the impact-pad feature matrix with its grouped split, fit time
# at 1 and 2 threads and single-sample predict latency (bench/compare_impact_pad.py, issue 4).
add_executable(underfoot_forest_bench_driver forest_bench_driver.cpp)
target_link_libraries(underfoot_forest_bench_driver PRIVATE underfoot_models_train underfoot_warnings nlohmann_json::nlohmann_json)
target_compile_options(underfoot_forest_bench_driver PRIVATE ${_underfoot_bench_opt})

# The wheel-energy setup (issue 5) against numpy / scikit-learn / xgboost's Python package: front
# end per frame, membership classifier step, detector fits and single-window predict latency
# (bench/compare_wheel_energy.py).
add_executable(underfoot_wheel_energy_bench_driver wheel_energy_bench_driver.cpp)
target_link_libraries(underfoot_wheel_energy_bench_driver PRIVATE underfoot_pipelines underfoot_warnings nlohmann_json::nlohmann_json)
target_compile_options(underfoot_wheel_energy_bench_driver PRIVATE ${_underfoot_bench_opt})

# The skin-vibration method (issue 6) against scikit-learn / numpy: the SVM grid search with
# repeated CV, single-record SVM predict, EM Gaussian-mixture fits and the tactile descriptors
# (bench/compare_skin_vibration.py).
add_executable(underfoot_skin_vibration_bench_driver skin_vibration_bench_driver.cpp)
target_link_libraries(underfoot_skin_vibration_bench_driver PRIVATE underfoot_pipelines underfoot_warnings nlohmann_json::nlohmann_json)
target_compile_options(underfoot_skin_vibration_bench_driver PRIVATE ${_underfoot_bench_opt})

# The forest of emlearn's published size figure, exported for the firmware size table (issue 7,
# scripts/mcu_check.sh, docs/mcu.md).
add_executable(underfoot_mcu_forest_reference mcu_forest_reference.cpp)
target_link_libraries(underfoot_mcu_forest_reference PRIVATE underfoot_pipelines fmt::fmt underfoot_warnings)
# The skin-vibration texture SVM, saved as a classifier file for `underfoot export` (issue 7).
add_executable(underfoot_mcu_svm_reference mcu_svm_reference.cpp)
target_link_libraries(underfoot_mcu_svm_reference PRIVATE underfoot_pipelines fmt::fmt underfoot_warnings)

# The live-stream soak test (bench/stream_soak.py): an endless simulated foot-force walk as text
# lines or binary sample frames, with the exact integer sums of what was written.
add_executable(underfoot_stream_feed stream_feed.cpp)
target_link_libraries(underfoot_stream_feed PRIVATE underfoot_pipelines CLI11::CLI11 fmt::fmt underfoot_warnings)
target_compile_options(underfoot_stream_feed PRIVATE ${_underfoot_bench_opt})

# The recipe runtime's live cost (issue 21): RecipeWindowClassifier::Classify per window of the
# BorealTC model and the replay speed of RecipeLiveRecognizer, on windows that
# bench/compare_recipe_live.py classifies with numpy + scikit-learn (our forest loaded into sklearn).
add_executable(underfoot_recipe_live_bench_driver recipe_live_bench_driver.cpp)
target_link_libraries(underfoot_recipe_live_bench_driver PRIVATE underfoot_pipelines underfoot_warnings nlohmann_json::nlohmann_json fmt::fmt)
target_compile_options(underfoot_recipe_live_bench_driver PRIVATE ${_underfoot_bench_opt})
# Its --quick mode as a test (two short BorealTC runs, a model trained by the script): it checks
# only that the outputs agree (features, probabilities, smoothing; the speed targets are warnings
# of the benchmark, never failures). Skipped (77) without ../shared/data/borealtc_husky beside the
# checkout or without Debian's numpy / scikit-learn; "heavy": the release test preset runs it.
if(BUILD_TESTING)
  add_test(NAME bench.recipe_live_quick
    COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/compare_recipe_live.py --quick --skip-missing
      --underfoot $<TARGET_FILE:underfoot> --driver $<TARGET_FILE:underfoot_recipe_live_bench_driver>
      --data ${CMAKE_SOURCE_DIR}/../shared/data/borealtc_husky --recipe ${CMAKE_SOURCE_DIR}/recipes/borealtc.toml
      --out ${CMAKE_CURRENT_BINARY_DIR}/recipe_live_quick.json)
  set_tests_properties(bench.recipe_live_quick PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300 LABELS heavy)
endif()
