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
