rgbd_add_test(slam_accuracy_test
  SOURCES slam_accuracy_test.cpp
  LIBS rgbd_slam_core rgbd_sources rgbd_trajectory_eval
  LABELS e2e
  # The back-end thread's timing shapes the result: measure while no other
  # test competes for the two cores.
  SERIAL)
target_compile_definitions(slam_accuracy_test PRIVATE RGBD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")


rgbd_add_test(slam_server_cli_test
  SOURCES slam_server_cli_test.cpp
  LIBS rgbd_common
  LABELS e2e)
add_dependencies(slam_server_cli_test slam_server slam_eval)

# sensor_agent -> slam_server over DDS as two real processes (one host).
rgbd_add_test(pipeline_replay_test
  SOURCES pipeline_replay_test.cpp
  LIBS rgbd_common rgbd_trajectory_eval
  LABELS e2e dds
  SERIAL)
target_compile_definitions(pipeline_replay_test PRIVATE RGBD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(pipeline_replay_test slam_server sensor_agent)
