# agent_frame_sink: the subscriber agent_cpu_benchmark.sh runs the agent against.
add_executable(agent_frame_sink agent_frame_sink_main.cpp)
target_link_libraries(agent_frame_sink PRIVATE rgbd_dds rgbd_idl CLI11::CLI11)
target_include_directories(agent_frame_sink PRIVATE ${PROJECT_SOURCE_DIR})
target_compile_definitions(agent_frame_sink PRIVATE RGBD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
set_target_properties(agent_frame_sink PROPERTIES RUNTIME_OUTPUT_DIRECTORY
                                                  ${PROJECT_BINARY_DIR}/benchmarks)
rgbd_set_warnings(agent_frame_sink)
