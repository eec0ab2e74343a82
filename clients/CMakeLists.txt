# Client-side tools. rgbd_trajectory_eval: TUM-benchmark trajectory metrics
# (pure, no DDS), shared by slam_eval and the tests.
add_library(rgbd_trajectory_eval eval/trajectory_eval.cpp)
target_include_directories(rgbd_trajectory_eval PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(rgbd_trajectory_eval PUBLIC rgbd_common Eigen3::Eigen)
rgbd_set_warnings(rgbd_trajectory_eval)

# rgbd_eval_plots: SVG figures of an evaluation (own writer, no plotting
# dependency), for slam_eval --plots.
add_library(rgbd_eval_plots eval/svg_plot.cpp eval/eval_plots.cpp)
target_link_libraries(rgbd_eval_plots PUBLIC rgbd_trajectory_eval)
rgbd_set_warnings(rgbd_eval_plots)

add_executable(slam_eval slam_eval_main.cpp)
target_link_libraries(slam_eval PRIVATE rgbd_trajectory_eval rgbd_eval_plots CLI11::CLI11)
rgbd_set_warnings(slam_eval)

# rgbd_planner_client: the planners' map-server client (request/reply over
# DDS with correlation ids and timeouts); callers never see DDS.
# Also the planner's local occupancy mirror of map/updates (the index is
# DDS-free, local_occupancy.*; the subscription is occupancy_mirror.*).
add_library(rgbd_planner_client planner/planner_client.cpp planner/local_occupancy.cpp
                                planner/occupancy_mirror.cpp)
target_include_directories(rgbd_planner_client PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(rgbd_planner_client PUBLIC rgbd_common Eigen3::Eigen
                                          PRIVATE rgbd_dds rgbd_wire rgbd_idl)
rgbd_set_warnings(rgbd_planner_client)

# map_query: one planner question from the command line.
add_executable(map_query map_query_main.cpp)
target_link_libraries(map_query PRIVATE rgbd_planner_client CLI11::CLI11)
target_compile_definitions(map_query
  PRIVATE RGBD_DEFAULT_DDS_XML="${PROJECT_SOURCE_DIR}/deploy/dds/one_host.xml")
rgbd_set_warnings(map_query)

# slam_viewer: the live web view (viewer/).
add_subdirectory(viewer)
