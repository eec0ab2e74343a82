# The planner's local occupancy mirror (DDS-free core) against the map core's
# own points query on a mapped scene, update by update.
rgbd_add_test(local_occupancy_test
  SOURCES local_occupancy_test.cpp
  LIBS rgbd_planner_client rgbd_map_core rgbd_sim rgbd_sources rgbd_codecs
  LABELS map QUICK)
target_compile_definitions(local_occupancy_test PRIVATE RGBD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
