# The one place where compiler warnings are set. Every target links underfoot_warnings.
# UNDERFOOT_WERROR (ON in CI and in every preset) turns warnings into errors.
add_library(underfoot_warnings INTERFACE)
target_compile_options(underfoot_warnings INTERFACE
  -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor -Wold-style-cast -Wcast-align
  -Woverloaded-virtual -Wnull-dereference -Wformat=2 -Wimplicit-fallthrough -Wmissing-declarations
  -Wundef -Wvla)
if(UNDERFOOT_WERROR)
  target_compile_options(underfoot_warnings INTERFACE -Werror)
endif()
