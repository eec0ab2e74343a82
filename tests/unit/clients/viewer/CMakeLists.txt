# The viewer: its configuration, the model (protocol messages from plain
# records) and the web server on real sockets.
find_package(Boost 1.74 REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)

rgbd_add_test(viewer_model_test
  SOURCES viewer_config_test.cpp viewer_model_test.cpp
  LIBS rgbd_viewer_core nlohmann_json::nlohmann_json
  LABELS unit QUICK)
target_compile_definitions(viewer_model_test PRIVATE RGBD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

rgbd_add_test(web_server_test
  SOURCES web_server_test.cpp
  LIBS rgbd_web_server Boost::headers nlohmann_json::nlohmann_json
  LABELS unit QUICK QUICK_EXCEPT "FallsBehind")

# The Foxglove channels from the model's messages, decoded with the generated
# protobuf classes; the schemas rebuilt into a descriptor pool.
rgbd_add_test(foxglove_channels_test
  SOURCES foxglove_channels_test.cpp
  LIBS rgbd_foxglove rgbd_foxglove_proto rgbd_codecs nlohmann_json::nlohmann_json
  LABELS unit QUICK)

# The Foxglove endpoint behind the web server on real sockets: subprotocol,
# subscribe, a slow client dropped to the latest state.
rgbd_add_test(foxglove_server_test
  SOURCES foxglove_server_test.cpp
  LIBS rgbd_foxglove rgbd_foxglove_proto rgbd_web_server Boost::headers nlohmann_json::nlohmann_json
  LABELS unit)
