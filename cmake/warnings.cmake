# The one place where compiler warnings are set. Every target links underfoot_warnings.
# -Wnull-dereference is left out: GCC 12 at -O3 reports false positives inside nlohmann/json.
# UNDERFOOT_WERROR (ON in CI and in every preset) turns warnings into errors.
add_library(underfoot_warnings INTERFACE)
target_compile_options(underfoot_warnings INTERFACE
  -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor -Wold-style-cast -Wcast-align
  -Woverloaded-virtual -Wformat=2 -Wimplicit-fallthrough -Wmissing-declarations
  -Wundef -Wvla)
if(UNDERFOOT_WERROR)
  target_compile_options(underfoot_warnings INTERFACE -Werror)
endif()
