# libFuzzer targets (docs/fuzzing.md): configure with the fuzz preset (clang, ASan + UBSan, the
# libraries instrumented with -fsanitize=fuzzer-no-link), run with scripts/fuzz.sh.
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "UNDERFOOT_FUZZ needs clang (libFuzzer): cmake --preset fuzz")
endif()
if(NOT CMAKE_CXX_FLAGS MATCHES "fuzzer-no-link")
  message(WARNING "UNDERFOOT_FUZZ without -fsanitize=fuzzer-no-link in CMAKE_CXX_FLAGS: the libraries get no "
                  "coverage instrumentation and the fuzzers see only their own code (use the fuzz preset)")
endif()

set(UNDERFOOT_FUZZ_SANITIZERS -fsanitize=fuzzer,address,undefined)

# underfoot_fuzz_target(<name> <libraries>...): <name>.cpp linked with libFuzzer's main.
function(underfoot_fuzz_target name)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE ${ARGN} underfoot_warnings)
  target_compile_options(${name} PRIVATE ${UNDERFOOT_FUZZ_SANITIZERS} -fno-sanitize-recover=all -fno-omit-frame-pointer)
  target_link_options(${name} PRIVATE ${UNDERFOOT_FUZZ_SANITIZERS})
endfunction()

underfoot_fuzz_target(fuzz_foot_force_csv underfoot_io fmt::fmt)
underfoot_fuzz_target(fuzz_recipe underfoot_pipelines)
underfoot_fuzz_target(fuzz_model_file underfoot_pipelines fmt::fmt nlohmann_json::nlohmann_json)
underfoot_fuzz_target(fuzz_sample_frames underfoot_core)
# The recipe runtime's live input (RecipeLineParser, RecipeLiveRecognizer) and its model files.
underfoot_fuzz_target(fuzz_recipe_lines underfoot_pipelines fmt::fmt nlohmann_json::nlohmann_json)
underfoot_fuzz_target(fuzz_recipe_model underfoot_pipelines fmt::fmt nlohmann_json::nlohmann_json)

add_custom_target(fuzz_all DEPENDS fuzz_foot_force_csv fuzz_recipe fuzz_model_file fuzz_sample_frames fuzz_recipe_lines
                                   fuzz_recipe_model)

# Seed helper (not a fuzz target): one small fitted classifier of each type as a model file.
add_executable(fuzz_make_classifier_seeds EXCLUDE_FROM_ALL make_classifier_seeds.cpp)
target_link_libraries(fuzz_make_classifier_seeds PRIVATE underfoot_models_train underfoot_io underfoot_warnings)
