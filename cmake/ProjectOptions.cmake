# Build-wide options, compiler warnings and ccache.
option(RGBD_AGENT_ONLY "Build only the sensor agent and what it needs (no Ceres, no OctoMap)" OFF)
option(RGBD_WARNINGS_AS_ERRORS "Treat compiler warnings as errors" OFF)
option(RGBD_BUILD_TESTS "Build the unit and integration tests" ON)
option(RGBD_BUILD_BENCHMARKS "Build the benchmarks" ON)

find_program(RGBD_CCACHE ccache)
if(RGBD_CCACHE AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${RGBD_CCACHE})
endif()

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# rgbd_set_warnings(<target>): the project's warning set on one target.
function(rgbd_set_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic)
  # The lock annotations of common/thread_annotations.hpp; checked wherever
  # clang builds (the CI's sanitizer and fuzzing build).
  if(CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    target_compile_options(${target} PRIVATE -Wthread-safety)
  endif()
  if(RGBD_WARNINGS_AS_ERRORS)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
endfunction()
