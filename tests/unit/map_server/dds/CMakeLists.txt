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

# Replies reach only the client that asked (the content filter on
# map/reply), with the unfiltered path as the control; the in-flight cap.
rgbd_add_test(planner_replies_test
  SOURCES planner_replies_test.cpp
  LIBS rgbd_map_node rgbd_planner_client rgbd_map_core rgbd_sim rgbd_sources rgbd_codecs
  LABELS map)
target_compile_definitions(planner_replies_test PRIVATE RGBD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# The reply writer sends each reply only to the client that asked (DATA
# submessages counted on its transport; intraprocess delivery off).
rgbd_add_test(planner_writer_filter_test
  SOURCES planner_writer_filter_test.cpp
  LIBS rgbd_map_node rgbd_planner_client rgbd_map_core rgbd_sim rgbd_sources rgbd_codecs
  LABELS map)
target_compile_definitions(planner_writer_filter_test PRIVATE RGBD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
