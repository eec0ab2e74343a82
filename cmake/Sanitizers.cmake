# Sanitizer and fuzzing builds. Included from the top-level CMakeLists.txt
# before any target exists, so the flags reach every target of the project
# (the generated IDL and protobuf libraries included). Third-party libraries
# (Fast DDS, OpenCV, Ceres, OctoMap, ...) come from Debian and stay
# uninstrumented.
#
#   -DRGBD_SANITIZE=address,undefined  ASan + UBSan (GCC or clang); tests/run_sanitized.sh address
#   -DRGBD_SANITIZE=thread             TSan (GCC or clang); tests/run_sanitized.sh thread
#   -DRGBD_FUZZ=ON                     clang only: libFuzzer targets in tests/fuzz/ (ASan + UBSan);
#                                      tests/fuzz/run_fuzzers.sh. The tests build in it too
#                                      (tests/run_sanitized.sh address --ci: both, one build)
#
# UBSan does not recover (-fno-sanitize-recover=undefined): undefined
# behaviour aborts the process, so a test that hits it fails.

set(RGBD_SANITIZE "" CACHE STRING "Sanitizers for every target: empty, address,undefined or thread")
set_property(CACHE RGBD_SANITIZE PROPERTY STRINGS "" "address,undefined" "thread")
option(RGBD_FUZZ "Build the libFuzzer targets of tests/fuzz (clang; ASan + UBSan everywhere)" OFF)

# Line tables only: readable stack traces at a fraction of the cost of -g.
if(CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  set(rgbd_sanitizer_debug -gline-tables-only)
else()
  set(rgbd_sanitizer_debug -g1)
endif()

if(RGBD_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "RGBD_FUZZ=ON needs clang++ (libFuzzer): configure with "
                        "-DCMAKE_CXX_COMPILER=clang++")
  endif()
  if(RGBD_SANITIZE AND NOT RGBD_SANITIZE STREQUAL "address,undefined")
    message(FATAL_ERROR "RGBD_FUZZ=ON implies RGBD_SANITIZE=address,undefined, "
                        "not '${RGBD_SANITIZE}'")
  endif()
  # Coverage instrumentation for the libraries; the fuzz executables link
  # libFuzzer itself with -fsanitize=fuzzer (tests/fuzz/CMakeLists.txt).
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined
                      -fno-omit-frame-pointer ${rgbd_sanitizer_debug})
  add_link_options(-fsanitize=address,undefined)
elseif(RGBD_SANITIZE)
  if(RGBD_SANITIZE STREQUAL "address,undefined")
    add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined)
  elseif(RGBD_SANITIZE STREQUAL "thread")
    add_compile_options(-fsanitize=thread)
  else()
    message(FATAL_ERROR "RGBD_SANITIZE must be empty, address,undefined or thread, "
                        "not '${RGBD_SANITIZE}'")
  endif()
  add_compile_options(-fno-omit-frame-pointer ${rgbd_sanitizer_debug})
  add_link_options(-fsanitize=${RGBD_SANITIZE})
endif()

# GCC's -Wmaybe-uninitialized gives false positives under the sanitizers'
# instrumentation (44 of them here, all inside <regex> and Boost.Beast), which
# would break a sanitized RGBD_WARNINGS_AS_ERRORS build; the normal build
# keeps the warning.
if(RGBD_SANITIZE AND RGBD_WARNINGS_AS_ERRORS AND CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  add_compile_options(-Wno-maybe-uninitialized)
endif()

# For tests that measure time: sanitized code runs 2-15x slower.
if(RGBD_FUZZ OR RGBD_SANITIZE)
  add_compile_definitions(RGBD_SANITIZED_BUILD=1)
endif()
