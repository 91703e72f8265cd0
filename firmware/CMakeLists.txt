# Cortex-M4F example: the heap-free core + features + kNN inference linked into a bare-metal image.
# The image must not pull in malloc (checked after linking) and its size is printed.
add_executable(foot_force_firmware foot_force_main.cpp)
target_link_libraries(foot_force_firmware PRIVATE underfoot_features underfoot_models underfoot_warnings)
set_target_properties(foot_force_firmware PROPERTIES SUFFIX ".elf")
find_program(UNDERFOOT_ARM_SIZE arm-none-eabi-size REQUIRED)
find_program(UNDERFOOT_ARM_NM arm-none-eabi-nm REQUIRED)
add_custom_command(TARGET foot_force_firmware POST_BUILD
  COMMAND ${CMAKE_COMMAND} -DNM=${UNDERFOOT_ARM_NM} -DELF=$<TARGET_FILE:foot_force_firmware>
          -P ${CMAKE_CURRENT_SOURCE_DIR}/check_no_heap.cmake
  COMMAND ${UNDERFOOT_ARM_SIZE} $<TARGET_FILE:foot_force_firmware>
  VERBATIM)
