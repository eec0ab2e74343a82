# Benchmarks: built with the project, run by hand (not part of ctest).
add_executable(slam_throughput_benchmark slam_throughput_benchmark.cpp)
target_link_libraries(slam_throughput_benchmark PRIVATE rgbd_slam_core rgbd_sources CLI11::CLI11)
target_compile_definitions(slam_throughput_benchmark PRIVATE RGBD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
set_target_properties(slam_throughput_benchmark PROPERTIES RUNTIME_OUTPUT_DIRECTORY
                                                           ${PROJECT_BINARY_DIR}/benchmarks)
rgbd_set_warnings(slam_throughput_benchmark)

foreach(part codecs dds agent)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${part}/CMakeLists.txt)
    add_subdirectory(${part})
  endif()
endforeach()

# pose_latency_benchmark: publish-to-pose latency of a slam_server child
# process over DDS on one host; runs the server binary of this build.
add_executable(pose_latency_benchmark pose_latency_benchmark.cpp)
target_link_libraries(pose_latency_benchmark PRIVATE rgbd_dds rgbd_wire rgbd_idl rgbd_sources
                                                     rgbd_codecs CLI11::CLI11)
target_compile_definitions(pose_latency_benchmark
  PRIVATE RGBD_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
          RGBD_SLAM_SERVER_PATH="$<TARGET_FILE:slam_server>")
set_target_properties(pose_latency_benchmark PROPERTIES RUNTIME_OUTPUT_DIRECTORY
                                                        ${PROJECT_BINARY_DIR}/benchmarks)
add_dependencies(pose_latency_benchmark slam_server)
rgbd_set_warnings(pose_latency_benchmark)

# map_integration_benchmark: keyframe integration and re-integration cost of
# the map core per resolution on fr1 depth.
add_executable(map_integration_benchmark map_integration_benchmark.cpp)
target_link_libraries(map_integration_benchmark PRIVATE rgbd_map_core rgbd_sources CLI11::CLI11)
target_compile_definitions(map_integration_benchmark PRIVATE RGBD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
set_target_properties(map_integration_benchmark PROPERTIES RUNTIME_OUTPUT_DIRECTORY
                                                           ${PROJECT_BINARY_DIR}/benchmarks)
rgbd_set_warnings(map_integration_benchmark)

# map_query_benchmark: planner point-query round trips to a real map_server
# process (1 and 8 clients), after a real mapping run of fr1_xyz.
add_executable(map_query_benchmark map_query_benchmark.cpp)
target_link_libraries(map_query_benchmark PRIVATE rgbd_planner_client CLI11::CLI11)
target_include_directories(map_query_benchmark PRIVATE ${PROJECT_SOURCE_DIR})
target_compile_definitions(map_query_benchmark
  PRIVATE RGBD_SOURCE_DIR="${PROJECT_SOURCE_DIR}" RGBD_BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}")
set_target_properties(map_query_benchmark PROPERTIES RUNTIME_OUTPUT_DIRECTORY
                                                     ${PROJECT_BINARY_DIR}/benchmarks)
add_dependencies(map_query_benchmark map_server slam_server sensor_agent)
rgbd_set_warnings(map_query_benchmark)

# viewer_load_benchmark: SLAM throughput with 0 and with 8 slam_viewer
# processes attached (each with a WebSocket client), real processes.
find_package(Boost 1.74 REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
add_executable(viewer_load_benchmark viewer_load_benchmark.cpp)
target_link_libraries(viewer_load_benchmark PRIVATE Boost::headers nlohmann_json::nlohmann_json
                                                    CLI11::CLI11 Threads::Threads)
target_include_directories(viewer_load_benchmark PRIVATE ${PROJECT_SOURCE_DIR})
target_compile_definitions(viewer_load_benchmark
  PRIVATE RGBD_SOURCE_DIR="${PROJECT_SOURCE_DIR}" RGBD_BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}")
set_target_properties(viewer_load_benchmark PROPERTIES RUNTIME_OUTPUT_DIRECTORY
                                                       ${PROJECT_BINARY_DIR}/benchmarks)
add_dependencies(viewer_load_benchmark map_server slam_server sensor_agent slam_viewer)
rgbd_set_warnings(viewer_load_benchmark)

# planner_worker: one planner process (a PlannerClient asking a mix of
# queries and checking every answer), started by the load and soak benchmarks.
add_executable(planner_worker planner_worker.cpp)
target_link_libraries(planner_worker PRIVATE rgbd_planner_client CLI11::CLI11)
target_include_directories(planner_worker PRIVATE ${PROJECT_SOURCE_DIR})
set_target_properties(planner_worker PROPERTIES RUNTIME_OUTPUT_DIRECTORY
                                                ${PROJECT_BINARY_DIR}/benchmarks)
rgbd_set_warnings(planner_worker)

# planner_load_benchmark: N planner_worker processes at full speed during a
# looping mapping run, against the same run without planners.
add_executable(planner_load_benchmark planner_load_benchmark.cpp)
target_link_libraries(planner_load_benchmark PRIVATE rgbd_dds rgbd_wire rgbd_idl CLI11::CLI11
                                                     Threads::Threads)
target_include_directories(planner_load_benchmark PRIVATE ${PROJECT_SOURCE_DIR})
target_compile_definitions(planner_load_benchmark
  PRIVATE RGBD_SOURCE_DIR="${PROJECT_SOURCE_DIR}" RGBD_BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}"
          RGBD_PLANNER_WORKER="$<TARGET_FILE:planner_worker>")
set_target_properties(planner_load_benchmark PROPERTIES RUNTIME_OUTPUT_DIRECTORY
                                                        ${PROJECT_BINARY_DIR}/benchmarks)
add_dependencies(planner_load_benchmark map_server slam_server sensor_agent planner_worker)
rgbd_set_warnings(planner_load_benchmark)

# soak_benchmark: the chain with a looping replay, viewer and planner for
# --duration seconds; resident memory of every process each second.
add_executable(soak_benchmark soak_benchmark.cpp)
target_link_libraries(soak_benchmark PRIVATE rgbd_planner_client rgbd_dds rgbd_wire rgbd_idl
                                             Boost::headers nlohmann_json::nlohmann_json
                                             CLI11::CLI11 Threads::Threads)
target_include_directories(soak_benchmark PRIVATE ${PROJECT_SOURCE_DIR})
target_compile_definitions(soak_benchmark
  PRIVATE RGBD_SOURCE_DIR="${PROJECT_SOURCE_DIR}" RGBD_BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}"
          RGBD_PLANNER_WORKER="$<TARGET_FILE:planner_worker>")
set_target_properties(soak_benchmark PROPERTIES RUNTIME_OUTPUT_DIRECTORY
                                                ${PROJECT_BINARY_DIR}/benchmarks)
add_dependencies(soak_benchmark map_server slam_server sensor_agent slam_viewer planner_worker)
rgbd_set_warnings(soak_benchmark)
