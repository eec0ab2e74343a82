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

# The Foxglove schemas: @foxglove/schemas (npm, pinned by foxglove/package-lock.json,
# installed by deploy/install_deps.sh) ships their definitions and proto
# generator, not .proto files: generate_protos.js writes them into the build
# tree, protoc compiles the ones served. Nothing generated is committed.
find_package(Protobuf 3.21 REQUIRED)
find_program(RGBD_NODE node)
set(fox_pkg ${CMAKE_CURRENT_SOURCE_DIR}/foxglove)
if(NOT RGBD_NODE OR NOT EXISTS ${fox_pkg}/node_modules/@foxglove/schemas/package.json)
  message(FATAL_ERROR "slam_viewer's Foxglove schemas need Node.js and `npm ci` in "
                      "${fox_pkg} (deploy/install_deps.sh does both)")
endif()
set(fox_gen ${CMAKE_CURRENT_BINARY_DIR}/foxglove_gen)
set(fox_messages CompressedImage FrameTransform PosesInFrame PointCloud PackedElementField Pose
                 Vector3 Quaternion)
set(fox_protos)
set(fox_sources)
foreach(m ${fox_messages})
  list(APPEND fox_protos ${fox_gen}/foxglove/${m}.proto)
  list(APPEND fox_sources ${fox_gen}/foxglove/${m}.pb.cc ${fox_gen}/foxglove/${m}.pb.h)
endforeach()
add_custom_command(
  OUTPUT ${fox_protos}
  COMMAND ${RGBD_NODE} ${fox_pkg}/generate_protos.js ${fox_gen}
  DEPENDS ${fox_pkg}/generate_protos.js ${fox_pkg}/package-lock.json
  COMMENT "Foxglove .proto files from @foxglove/schemas"
  VERBATIM)
list(TRANSFORM fox_messages PREPEND foxglove/ OUTPUT_VARIABLE fox_relative)
list(TRANSFORM fox_relative APPEND .proto)
add_custom_command(
  OUTPUT ${fox_sources}
  COMMAND protobuf::protoc -I${fox_gen} -I${Protobuf_INCLUDE_DIRS} --cpp_out=${fox_gen}
          ${fox_relative}
  DEPENDS ${fox_protos} protobuf::protoc
  COMMENT "protoc: Foxglove schemas"
  VERBATIM)
add_library(rgbd_foxglove_proto STATIC ${fox_sources})
# SYSTEM: what protoc emits is not ours to fix (no rgbd_set_warnings either).
target_include_directories(rgbd_foxglove_proto SYSTEM PUBLIC ${fox_gen})
target_link_libraries(rgbd_foxglove_proto PUBLIC protobuf::libprotobuf)

add_library(rgbd_foxglove foxglove_channels.cpp foxglove_server.cpp)
target_link_libraries(rgbd_foxglove PUBLIC rgbd_viewer_core
                                    PUBLIC nlohmann_json::nlohmann_json
                                    PRIVATE rgbd_foxglove_proto
                                            Boost::headers Threads::Threads)
rgbd_set_warnings(rgbd_foxglove)

add_executable(slam_viewer viewer_main.cpp)
target_link_libraries(slam_viewer PRIVATE rgbd_viewer_node rgbd_web_server rgbd_foxglove
                                          CLI11::CLI11)
rgbd_set_warnings(slam_viewer)
