# rgbd_map_node: the map server on DDS (request handler, the node). The
# algorithms stay in rgbd_map_core, which never sees a DDS header.
add_library(rgbd_map_node
  map_node.cpp
  map_service.cpp
)
target_include_directories(rgbd_map_node PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(rgbd_map_node PUBLIC rgbd_map_core rgbd_idl PRIVATE rgbd_dds rgbd_wire)
rgbd_set_warnings(rgbd_map_node)
