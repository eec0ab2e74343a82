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
