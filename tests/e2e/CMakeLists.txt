rgbd_add_test(slam_accuracy_test
  SOURCES slam_accuracy_test.cpp
  LIBS rgbd_slam_core rgbd_sim rgbd_sources rgbd_trajectory_eval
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
target_compile_definitions(slam_server_cli_test PRIVATE RGBD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# sensor_agent -> slam_server over DDS as two real processes (one host).
rgbd_add_test(pipeline_replay_test
  SOURCES pipeline_replay_test.cpp
  LIBS rgbd_common rgbd_trajectory_eval
  LABELS e2e
  SERIAL)
target_compile_definitions(pipeline_replay_test PRIVATE RGBD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(pipeline_replay_test slam_server sensor_agent)

# The agent and the server on two network namespaces joined by a veth pair,
# on the LAN profile (UDP only), also over a lossy link (--dds-test-loss:
# reliable replay and live 30 Hz). Needs root (skips otherwise); serial because
# discovery and the SLAM back-end's timing suffer when the cores are busy.
# One label only: rgbd_add_test hands a label list to gtest_discover_tests
# unquoted, so a second label would swallow RUN_SERIAL.
rgbd_add_test(two_host_netns_test
  SOURCES two_host_netns_test.cpp
  LIBS rgbd_common rgbd_trajectory_eval
  LABELS netns
  SERIAL)
target_compile_definitions(two_host_netns_test PRIVATE RGBD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(two_host_netns_test slam_server sensor_agent)

# deploy/systemd/: systemd-analyze verify and security on the units, and the
# units' command lines run against this build (see the script's header).
add_test(NAME systemd_units
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/systemd_units_test.sh ${PROJECT_SOURCE_DIR}
          ${CMAKE_RUNTIME_OUTPUT_DIRECTORY})
set_tests_properties(systemd_units PROPERTIES LABELS "deploy" SKIP_RETURN_CODE 77)

# agent -> slam_server -> map_server with a planner client, then a restart
# of the map server from its saved map, where the same planner code makes the
# same plan against the server and against that map loaded in process.
rgbd_add_test(map_pipeline_test
  SOURCES map_pipeline_test.cpp
  LIBS rgbd_planner_client rgbd_map_core
  LABELS e2e
  SERIAL)
target_compile_definitions(map_pipeline_test PRIVATE RGBD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(map_pipeline_test slam_server sensor_agent map_server)

# map/updates: agent -> slam_server -> map_server with a viewer-like reader
# from the start and one joining late; both must end at the saved map.
rgbd_add_test(map_updates_test
  SOURCES map_updates_test.cpp
  LIBS rgbd_map_core rgbd_dds rgbd_wire
  LABELS e2e
  SERIAL)
target_compile_definitions(map_updates_test PRIVATE RGBD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(map_updates_test slam_server sensor_agent map_server)

# The viewer's page in headless Chromium (chromedriver) during a real run:
# two viewer processes, three browsers, a late page and a late viewer.
find_package(Boost 1.74 REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
rgbd_add_test(viewer_browser_test
  SOURCES viewer_browser_test.cpp
  LIBS rgbd_common Boost::headers nlohmann_json::nlohmann_json
  LABELS e2e
  SERIAL)
target_compile_definitions(viewer_browser_test PRIVATE RGBD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(viewer_browser_test slam_server sensor_agent map_server slam_viewer)

# kill -9 of the agent mid-stream, then a new agent run: the server notices
# (liveliness) and continues the same map with the new stream.
rgbd_add_test(agent_restart_test
  SOURCES agent_restart_test.cpp
  LIBS rgbd_common rgbd_trajectory_eval
  LABELS e2e
  SERIAL)
target_compile_definitions(agent_restart_test PRIVATE RGBD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(agent_restart_test slam_server sensor_agent)

# kill -9 of the map server mid-run, then map_server --resume: answers from
# the autosave at once and takes no keyframe of the history twice.
rgbd_add_test(map_recovery_test
  SOURCES map_recovery_test.cpp
  LIBS rgbd_planner_client
  LABELS e2e
  SERIAL)
target_compile_definitions(map_recovery_test PRIVATE RGBD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(map_recovery_test slam_server sensor_agent map_server)

# kill -9 of the SLAM server mid-stream, per pace (recorded on replay and on
# live QoS, reliable): the agent neither hangs nor grows, counts what no
# consumer acknowledged, and (live) goes on with a restarted server.
rgbd_add_test(server_death_test
  SOURCES server_death_test.cpp
  LIBS rgbd_common
  LABELS e2e
  SERIAL)
target_compile_definitions(server_death_test PRIVATE RGBD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(server_death_test slam_server sensor_agent)

# SIGTERM to each process in turn mid-run: exit 0, counters, complete
# trajectory and map files, no temporary files left.
rgbd_add_test(sigterm_shutdown_test
  SOURCES sigterm_shutdown_test.cpp
  LIBS rgbd_common octomap octomath
  LABELS e2e
  SERIAL)
target_compile_definitions(sigterm_shutdown_test PRIVATE RGBD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(sigterm_shutdown_test slam_server sensor_agent map_server slam_viewer)

# The walking robot in its gravity frame: up, the camera's height, and the
# elevation against the mockup's known heights (the SLAM core and the map
# core in process).
rgbd_add_test(walking_map_frame_test
  SOURCES walking_map_frame_test.cpp
  LIBS rgbd_slam_core rgbd_map_core rgbd_sim rgbd_sources rgbd_trajectory_eval
  LABELS e2e)
target_compile_definitions(walking_map_frame_test PRIVATE RGBD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# slam_viewer's Foxglove WebSocket endpoint during a real run, read by a
# Node.js client on @foxglove/ws-protocol + protobufjs
# (clients/viewer/foxglove, `npm ci` by deploy/install_deps.sh).
rgbd_add_test(foxglove_test
  SOURCES foxglove_test.cpp
  LIBS rgbd_common Boost::headers nlohmann_json::nlohmann_json
  LABELS e2e
  SERIAL)
target_compile_definitions(foxglove_test PRIVATE RGBD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(foxglove_test slam_server sensor_agent map_server slam_viewer)
