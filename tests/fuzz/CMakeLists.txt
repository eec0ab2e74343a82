# libFuzzer targets (RGBD_FUZZ=ON, clang): one per kind of input from
# outside. The libraries are built with -fsanitize=fuzzer-no-link,address,
# undefined (cmake/Sanitizers.cmake); these executables link libFuzzer.
# Run them with tests/fuzz/run_fuzzers.sh; seeds in corpus/<target>/
# (tests/fuzz/make_seeds.sh), dictionaries in dict/.

# rgbd_add_fuzzer(<name> SOURCES <files...> LIBS <targets...>)
function(rgbd_add_fuzzer name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS})
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/fuzz)
  rgbd_set_warnings(${name})
  set_property(GLOBAL APPEND PROPERTY RGBD_FUZZ_TARGETS ${name})
endfunction()

foreach(codec png16 zstd rvl)
  if(codec STREQUAL "png16")
    set(enum kPng16)
  elseif(codec STREQUAL "zstd")
    set(enum kZstd)
  else()
    set(enum kRvl)
  endif()
  rgbd_add_fuzzer(fuzz_depth_${codec} SOURCES fuzz_depth.cpp LIBS rgbd_codecs)
  target_compile_definitions(fuzz_depth_${codec} PRIVATE RGBD_FUZZ_DEPTH_CODEC=${enum})
endforeach()

rgbd_add_fuzzer(fuzz_jpeg SOURCES fuzz_jpeg.cpp LIBS rgbd_codecs)
rgbd_add_fuzzer(fuzz_frame_message SOURCES fuzz_frame_message.cpp LIBS rgbd_wire rgbd_idl)
# The request handler's source, not rgbd_map_node: that library also holds the
# DDS node (map_node.cpp, and through it rgbd_dds), which this target never
# runs and which the CI's sanitized build (tests/run_sanitized.sh address
# --ci) would compile for this target alone.
rgbd_add_fuzzer(fuzz_map_request
  SOURCES fuzz_map_request.cpp ${PROJECT_SOURCE_DIR}/map_server/dds/map_service.cpp
  LIBS rgbd_map_core rgbd_wire rgbd_idl)
rgbd_add_fuzzer(fuzz_map_state SOURCES fuzz_map_state.cpp LIBS rgbd_map_core)
rgbd_add_fuzzer(fuzz_map_update SOURCES fuzz_map_update.cpp LIBS rgbd_wire rgbd_idl)
rgbd_add_fuzzer(fuzz_recording SOURCES fuzz_recording.cpp LIBS rgbd_recording)
# The agent's and the viewer's config sources, not their libraries: those also
# hold the agent's runner, frame producer and OpenNI2 source and the viewer's
# model, which this target never runs and the CI's sanitized build would
# compile for it alone. Their libraries' definitions (default file paths)
# come along. The map core is built for the map targets anyway. The SLAM
# config needs the back-end's config loader, which lives in backend.cpp
# beside the Ceres code, so it links the whole rgbd_slam_core.
rgbd_add_fuzzer(fuzz_config
  SOURCES fuzz_config.cpp ${PROJECT_SOURCE_DIR}/sensor_agent/agent_config.cpp
          ${PROJECT_SOURCE_DIR}/clients/viewer/viewer_config.cpp
  LIBS rgbd_slam_core rgbd_map_core rgbd_sim rgbd_sources rgbd_codecs rgbd_common yaml-cpp)
target_compile_definitions(fuzz_config
  PRIVATE $<TARGET_PROPERTY:rgbd_agent_pipeline,COMPILE_DEFINITIONS>
          $<TARGET_PROPERTY:rgbd_viewer_core,COMPILE_DEFINITIONS>)
rgbd_add_fuzzer(fuzz_tum SOURCES fuzz_tum.cpp LIBS rgbd_common)

# Writes the generated seeds (make_seeds.sh); an ordinary program.
add_executable(fuzz_seed_writer seed_writer.cpp)
target_link_libraries(fuzz_seed_writer PRIVATE rgbd_wire rgbd_idl rgbd_recording rgbd_codecs
                                               rgbd_map_core opencv_imgcodecs opencv_imgproc)
target_include_directories(fuzz_seed_writer PRIVATE ${PROJECT_SOURCE_DIR})
set_target_properties(fuzz_seed_writer PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/fuzz)
rgbd_set_warnings(fuzz_seed_writer)

# `cmake --build DIR --target fuzzers` builds every fuzz target and the seed
# writer; `--target fuzz_targets` the fuzz targets only (the CI step,
# tests/run_sanitized.sh address --ci: one goal, so make runs their
# compilations in parallel instead of one target after the other).
get_property(fuzz_targets GLOBAL PROPERTY RGBD_FUZZ_TARGETS)
add_custom_target(fuzz_targets DEPENDS ${fuzz_targets})
add_custom_target(fuzzers DEPENDS fuzz_targets fuzz_seed_writer)
