include(GoogleTest)

# rgbd_add_test(<name> SOURCES <files...> LIBS <targets...> [LABELS <label>] [SERIAL])
# One GoogleTest executable, registered with CTest test by test. One label
# only: gtest_discover_tests splits a list into separate property arguments,
# and the next property (RUN_SERIAL) is then silently lost.
function(rgbd_add_test name)
  cmake_parse_arguments(ARG "SERIAL" "" "SOURCES;LIBS;LABELS" ${ARGN})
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
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS "${ARG_LABELS}"
                                                                RUN_SERIAL ${serial})
endfunction()

foreach(area common sources codecs dds wire recording agent eval backend slam node map viewer)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/unit/${area}/CMakeLists.txt)
    add_subdirectory(unit/${area})
  endif()
endforeach()
add_subdirectory(e2e)
add_subdirectory(security)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/benchmarks/CMakeLists.txt AND RGBD_BUILD_BENCHMARKS)
  add_subdirectory(benchmarks)
endif()
