# rgbd_slam_node: the SLAM server on DDS (frame intake, the node). The
# algorithms stay in rgbd_slam_core, which never sees a DDS header.
add_library(rgbd_slam_node
  frame_intake.cpp
  slam_node.cpp
)
target_include_directories(rgbd_slam_node PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(rgbd_slam_node PUBLIC rgbd_slam_core rgbd_codecs
                                     PRIVATE rgbd_dds rgbd_wire rgbd_idl)
rgbd_set_warnings(rgbd_slam_node)
