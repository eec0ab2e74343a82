add_subdirectory(core)
add_subdirectory(dds)

# slam_server: one executable for both modes (offline and on DDS).
add_executable(slam_server main.cpp)
target_link_libraries(slam_server PRIVATE rgbd_slam_node rgbd_slam_core rgbd_sim rgbd_sources CLI11::CLI11)
target_compile_definitions(slam_server
  PRIVATE RGBD_DEFAULT_DDS_XML="${PROJECT_SOURCE_DIR}/deploy/dds/one_host.xml")
rgbd_set_warnings(slam_server)
