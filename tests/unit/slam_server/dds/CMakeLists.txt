rgbd_add_test(frame_intake_test SOURCES frame_intake_test.cpp LIBS rgbd_slam_node rgbd_codecs
              LABELS node QUICK)

# A real slam_server process on a private domain (one host).
rgbd_add_test(slam_node_process_test SOURCES slam_node_process_test.cpp
              LIBS rgbd_dds rgbd_wire rgbd_idl rgbd_sources rgbd_codecs LABELS node SERIAL)
target_compile_definitions(slam_node_process_test PRIVATE RGBD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(slam_node_process_test slam_server)
