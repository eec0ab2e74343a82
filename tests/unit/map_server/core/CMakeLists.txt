# Unit tests of the map core on the synthetic desk scene (5 cm voxels).
rgbd_add_test(map_core_test
  SOURCES map_config_test.cpp keyframe_cloud_test.cpp key_update_test.cpp occupancy_map_test.cpp
          map_queries_test.cpp map_files_test.cpp map_resume_test.cpp
  LIBS rgbd_map_core rgbd_sim rgbd_sources rgbd_codecs
  LABELS map QUICK)
target_compile_definitions(map_core_test PRIVATE RGBD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# Query latency while the worker integrates. Serial: it measures time.
rgbd_add_test(map_concurrency_test
  SOURCES map_concurrency_test.cpp
  LIBS rgbd_map_core rgbd_sim rgbd_sources rgbd_codecs
  LABELS map
  SERIAL)

# map/updates: occupied leaves of real and hand-made trees, diffs and the
# publication policy (map core), and the receiver's state machine
# (rgbd_common, no OctoMap).
rgbd_add_test(voxel_delta_test
  SOURCES voxel_delta_test.cpp update_policy_test.cpp
  LIBS rgbd_map_core rgbd_sim rgbd_sources rgbd_codecs
  LABELS map QUICK)
rgbd_add_test(voxel_mirror_test
  SOURCES voxel_mirror_test.cpp
  LIBS rgbd_common
  LABELS map QUICK)
