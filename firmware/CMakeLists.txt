# Example firmware (issue 7, docs/mcu.md): foot-force recognition, the impact-pad random forest and
# the wheel-energy classifier, each with its size baseline (the same image without the recognition),
# plus a bare forest for the size comparison with emlearn. Each image is main + model_info (a second
# translation unit including the same generated model header) + the platform layer.
#
# Cross builds (arm-none-eabi) give bare-metal images for qemu's MPS2 boards (startup, linker script,
# semihosting output); host builds give native programs from the same sources (stdout output), the
# host side of the emulator comparison and the callgrind instruction counts.
#
# UNDERFOOT_MCU_GEN_DIR holds the headers `underfoot export` wrote (scripts/mcu_check.sh):
#   <dir>/<kind>/model.h and <dir>/<kind>/input.h for kind in foot_force, impact_pad,
#   impact_pad_int16, wheel_energy, forest10, forest10_int16, svm.
set(UNDERFOOT_MCU_GEN_DIR "" CACHE PATH "Folder of the headers written by underfoot export (scripts/mcu_check.sh)")
if(NOT UNDERFOOT_MCU_GEN_DIR OR NOT EXISTS "${UNDERFOOT_MCU_GEN_DIR}/foot_force/model.h")
  message(FATAL_ERROR "UNDERFOOT_MCU_GEN_DIR='${UNDERFOOT_MCU_GEN_DIR}' holds no exported headers: run scripts/mcu_check.sh, "
                      "which exports the models and then configures this build")
endif()

set(platform ${CMAKE_CURRENT_SOURCE_DIR}/platform)
if(CMAKE_CROSSCOMPILING)
  set(platform_sources ${platform}/startup.cpp ${platform}/format.cpp ${platform}/platform_target.cpp)
  find_program(UNDERFOOT_ARM_SIZE arm-none-eabi-size REQUIRED)
  find_program(UNDERFOOT_ARM_NM arm-none-eabi-nm REQUIRED)
else()
  set(platform_sources ${platform}/format.cpp ${platform}/platform_host.cpp)
endif()

# underfoot_firmware(<name> <main source> <generated kind> <empty 0|1>)
function(underfoot_firmware name main kind empty)
  set(sources ${main} ${platform_sources})
  if(NOT empty)
    list(APPEND sources ${CMAKE_CURRENT_SOURCE_DIR}/model_info.cpp)
  endif()
  add_executable(${name} ${sources})
  target_include_directories(${name} PRIVATE ${platform} ${CMAKE_CURRENT_SOURCE_DIR} ${UNDERFOOT_MCU_GEN_DIR}/${kind})
  target_compile_definitions(${name} PRIVATE UNDERFOOT_FW_EMPTY=${empty})
  target_link_libraries(${name} PRIVATE underfoot_features underfoot_models underfoot_warnings)
  if(CMAKE_CROSSCOMPILING)
    # -Os for size; the C++ runtime without exceptions or RTTI; our own startup (no crt0).
    target_compile_options(${name} PRIVATE -Os -fno-exceptions -fno-rtti -fno-threadsafe-statics)
    target_link_options(${name} PRIVATE -nostartfiles -T ${platform}/mps2.ld -Wl,--gc-sections -Wl,-Map=$<TARGET_FILE:${name}>.map)
    target_link_libraries(${name} PRIVATE m)
    set_target_properties(${name} PROPERTIES SUFFIX ".elf" LINK_DEPENDS ${platform}/mps2.ld)
    add_custom_command(TARGET ${name} POST_BUILD
      COMMAND ${CMAKE_COMMAND} -DNM=${UNDERFOOT_ARM_NM} -DELF=$<TARGET_FILE:${name}> -P ${CMAKE_CURRENT_SOURCE_DIR}/check_no_heap.cmake
      VERBATIM)
  endif()
endfunction()

foreach(kind foot_force impact_pad impact_pad_int16 wheel_energy forest10 forest10_int16 svm)
  if(kind MATCHES "^impact_pad")
    set(main impact_pad_main.cpp)
  elseif(kind MATCHES "^forest10")
    set(main forest_main.cpp)
  else()
    set(main ${kind}_main.cpp)
  endif()
  underfoot_firmware(fw_${kind} ${CMAKE_CURRENT_SOURCE_DIR}/${main} ${kind} 0)
  underfoot_firmware(fw_${kind}_empty ${CMAKE_CURRENT_SOURCE_DIR}/${main} ${kind} 1)
endforeach()
# Recipe models: the BorealTC ones (issue 21) exported only when the recordings are there to train
# them on; recipe_feet, the foot-force preset with the fused vote, from simulated walks.
foreach(kind recipe recipe_mixed recipe_feet)
  if(EXISTS "${UNDERFOOT_MCU_GEN_DIR}/${kind}/model.h")
    underfoot_firmware(fw_${kind} ${CMAKE_CURRENT_SOURCE_DIR}/recipe_main.cpp ${kind} 0)
    underfoot_firmware(fw_${kind}_empty ${CMAKE_CURRENT_SOURCE_DIR}/recipe_main.cpp ${kind} 1)
  endif()
endforeach()

# The platform's self-test (formatting, init_array, libm, stack painting, exit codes): its output
# must be the same on the host and under qemu, and a non-zero exit code must reach qemu's status
# (scripts/mcu_check.sh), since the comparison relies on both.
foreach(variant 0 1)
  set(name fw_platform_selftest)
  if(variant)
    set(name fw_platform_selftest_exit7)
  endif()
  if(CMAKE_CROSSCOMPILING)
    add_executable(${name} ${platform}/selftest_main.cpp ${platform_sources})
    target_compile_options(${name} PRIVATE -Os -fno-exceptions -fno-rtti -fno-threadsafe-statics)
    target_link_options(${name} PRIVATE -nostartfiles -T ${platform}/mps2.ld -Wl,--gc-sections)
    target_link_libraries(${name} PRIVATE m)
    set_target_properties(${name} PROPERTIES SUFFIX ".elf" LINK_DEPENDS ${platform}/mps2.ld)
  else()
    add_executable(${name} ${platform}/selftest_main.cpp ${platform_sources})
  endif()
  target_include_directories(${name} PRIVATE ${platform})
  target_compile_definitions(${name} PRIVATE UNDERFOOT_SELFTEST_EXIT=${variant})
  target_link_libraries(${name} PRIVATE underfoot_warnings)
endforeach()
