# map_server: the dense map process. core/ is the DDS-free library, dds/ the
# request/reply service and node. OctoMap is found here so that every
# subdirectory sees its targets (octomap, octomath).
find_package(octomap REQUIRED)
add_subdirectory(core)
add_subdirectory(dds)

# map_server: the executable.
add_executable(map_server main.cpp)
target_link_libraries(map_server PRIVATE rgbd_map_node rgbd_map_core CLI11::CLI11)
target_compile_definitions(map_server
  PRIVATE RGBD_DEFAULT_DDS_XML="${PROJECT_SOURCE_DIR}/deploy/dds/one_host.xml")
rgbd_set_warnings(map_server)
