# The map server's DDS side: the request handler on plain messages, and the
# same planner code against the in-process map and a MapNode over DDS.
# The map service's request handler on plain messages (no DDS entities).
rgbd_add_test(map_service_test
  SOURCES map_service_test.cpp
  LIBS rgbd_map_node rgbd_map_core rgbd_sim rgbd_sources rgbd_codecs
  LABELS map QUICK)
target_compile_definitions(map_service_test PRIVATE RGBD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# One planner function against MapQuery&: the in-process map and a
# PlannerClient talking to a real MapNode over DDS (private domain, one-host
# profile) serving that map give identical answers.
rgbd_add_test(map_query_parity_test
  SOURCES map_query_parity_test.cpp
  LIBS rgbd_map_node rgbd_planner_client rgbd_map_core rgbd_sim rgbd_sources rgbd_codecs
  LABELS map)
target_compile_definitions(map_query_parity_test PRIVATE RGBD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
