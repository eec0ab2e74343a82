# The viewer: rgbd_viewer_core (the state and the browser protocol, no DDS,
# no sockets), rgbd_web_server (HTTP + WebSocket, Boost.Beast), rgbd_viewer_node
# (the DDS subscriptions) and the slam_viewer executable. The page is in web/
# (three.js from npm, installed by deploy/install_deps.sh).
find_package(Boost 1.74 REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)

add_library(rgbd_viewer_core viewer_model.cpp viewer_config.cpp)
target_include_directories(rgbd_viewer_core PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(rgbd_viewer_core PUBLIC rgbd_common rgbd_codecs
                                       PRIVATE nlohmann_json::nlohmann_json)
target_compile_definitions(rgbd_viewer_core
  PRIVATE RGBD_DEFAULT_WEB_ROOT="${CMAKE_CURRENT_SOURCE_DIR}/web"
          RGBD_DEFAULT_DDS_XML="${PROJECT_SOURCE_DIR}/deploy/dds/one_host.xml")
rgbd_set_warnings(rgbd_viewer_core)

add_library(rgbd_web_server web_server.cpp)
target_link_libraries(rgbd_web_server PUBLIC rgbd_viewer_core PRIVATE Boost::headers Threads::Threads)
rgbd_set_warnings(rgbd_web_server)

add_library(rgbd_viewer_node viewer_node.cpp)
target_link_libraries(rgbd_viewer_node PUBLIC rgbd_viewer_core PRIVATE rgbd_wire rgbd_dds rgbd_idl)
rgbd_set_warnings(rgbd_viewer_node)

add_executable(slam_viewer viewer_main.cpp)
target_link_libraries(slam_viewer PRIVATE rgbd_viewer_node rgbd_web_server CLI11::CLI11)
rgbd_set_warnings(slam_viewer)
