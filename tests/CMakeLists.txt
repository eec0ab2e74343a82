include(GoogleTest)

# rgbd_add_test(<name> SOURCES <files...> LIBS <targets...> [LABELS <label>] [SERIAL]
#               [QUICK [QUICK_EXCEPT <regex>]])
# One GoogleTest executable, registered with CTest test by test. One label
# only: gtest_discover_tests splits a list into separate property arguments,
# and the next property (RUN_SERIAL) is then silently lost. QUICK adds the
# label `quick` (the edit-compile loop: `ctest -L quick`, every test under
# about 2 s) to each discovered test, except those whose name matches
# QUICK_EXCEPT; it is applied after discovery by a CTest include file of its
# own, which sets both labels at once.
function(rgbd_add_test name)
  cmake_parse_arguments(ARG "SERIAL;QUICK" "QUICK_EXCEPT" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest_main GTest::gmock)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE RGBD_TEST_DATA_DIR="${RGBD_DATA_DIR}"
                                             RGBD_BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}")
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tests)
  rgbd_set_warnings(${name})
  list(LENGTH ARG_LABELS label_count)
  if(label_count GREATER 1)
    message(FATAL_ERROR "rgbd_add_test(${name}): one label only, got '${ARG_LABELS}'")
  endif()
  set(serial FALSE)
  if(ARG_SERIAL)
    set(serial TRUE)
  endif()
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 TEST_LIST ${name}_TESTS
                       PROPERTIES LABELS "${ARG_LABELS}" RUN_SERIAL ${serial})
  if(ARG_QUICK)
    set(script "${CMAKE_CURRENT_BINARY_DIR}/${name}_quick.cmake")
    file(WRITE "${script}"
         "foreach(test IN LISTS ${name}_TESTS)\n"
         "  if(\"${ARG_QUICK_EXCEPT}\" STREQUAL \"\" OR NOT test MATCHES \"${ARG_QUICK_EXCEPT}\")\n"
         "    set_tests_properties(\"\${test}\" PROPERTIES LABELS \"${ARG_LABELS};quick\")\n"
         "  endif()\n"
         "endforeach()\n")
    set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES "${script}")
  endif()
endfunction()

# Unit tests: tests/unit/<folder> tests the source folder <folder>.
foreach(area common sensor_agent slam_server map_server clients)
  add_subdirectory(unit/${area})
endforeach()
add_subdirectory(e2e)
add_subdirectory(security)

# Clang's thread-safety analysis of the lock annotations (GUARDED_BY,
# REQUIRES; common/thread_annotations.hpp) on every annotated source, with
# this build's compile commands; GCC ignores them. Skipped without clang++.
add_test(NAME thread_safety_analysis
         COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/static/check_thread_safety.py
                 ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR})
set_tests_properties(thread_safety_analysis PROPERTIES LABELS "static" SKIP_RETURN_CODE 77)
# The accuracy protocol never reads the held-out frames 500.. of fr1_xyz: it
# refuses them (with why) unless told that this is the acceptance run.
add_test(NAME accuracy_protocol_refuses_held_out_frames
         COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/benchmarks/accuracy_protocol.py
                 --sequence ${CMAKE_CURRENT_SOURCE_DIR} --last 600)
set_tests_properties(accuracy_protocol_refuses_held_out_frames PROPERTIES LABELS "static;quick"
                     PASS_REGULAR_EXPRESSION "frames 500[.][.] are held out; --last 600 needs --acceptance")
# The cross-built arm64 agent (deploy/cross/build_arm64.sh) under qemu-aarch64
# against this build's slam_server over DDS: 200 of 200 frames, ATE within
# 1 mm of the native agent's run. Label `arm64`, opt-in: the arm64 sysroot
# and the cross build take longer than the CI's budget allows, so
# deploy/run_tests.sh runs ctest with -LE arm64, and without a cross build
# the test is skipped (77). Run: ctest --test-dir build -L arm64 --output-on-failure
set(RGBD_ARM64_BUILD_DIR "${PROJECT_SOURCE_DIR}/build-arm64" CACHE PATH
    "The cross build of deploy/cross/build_arm64.sh that the arm64 test runs")
add_test(NAME arm64_agent_replay
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cross/arm64_agent_test.sh
          --native-bin ${CMAKE_RUNTIME_OUTPUT_DIRECTORY} --arm64-build ${RGBD_ARM64_BUILD_DIR}
          --dataset ${RGBD_DATA_DIR}/rgbd_dataset_freiburg1_xyz)
set_tests_properties(arm64_agent_replay PROPERTIES LABELS "arm64" SKIP_RETURN_CODE 77 TIMEOUT 2400
                                                   RUN_SERIAL TRUE)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/benchmarks/CMakeLists.txt AND RGBD_BUILD_BENCHMARKS)
  add_subdirectory(benchmarks)
endif()
