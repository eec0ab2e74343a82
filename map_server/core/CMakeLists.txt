# rgbd_map_core: the map server's algorithms (no DDS): keyframe clouds,
# OctoMap integration and re-integration after graph updates, queries,
# map files. Public headers include no OctoMap header except via
# read_tree()'s forward declaration.
find_package(octomap REQUIRED)

add_library(rgbd_map_core STATIC
  integration_worker.cpp
  key_update.cpp
  keyframe_cloud.cpp
  map_config.cpp
  map_files.cpp
  occupancy_map.cpp
  persistence.cpp
  tree_pair.cpp
  tree_queries.cpp
  update_policy.cpp
  voxel_delta.cpp
)
target_link_libraries(rgbd_map_core
  PUBLIC rgbd_common rgbd_codecs octomap octomath Eigen3::Eigen Threads::Threads)
# OctoMap's headers are not ours to fix.
target_include_directories(rgbd_map_core SYSTEM PUBLIC ${OCTOMAP_INCLUDE_DIRS})
rgbd_set_warnings(rgbd_map_core)
