# sensor_agent/: the robot-side sources and process. Builds in every
# configuration, the agent-only one included.
find_package(PkgConfig REQUIRED)
pkg_check_modules(OPENNI2 REQUIRED IMPORTED_TARGET libopenni2)

# rgbd_recording: the agent's recording file (protobuf, idl/proto).
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/recording/CMakeLists.txt)
  add_subdirectory(recording)
endif()

# rgbd_agent: the robot-only parts (OpenNI2 device and .oni file source).
add_library(rgbd_agent
  openni2_source.cpp
)
target_include_directories(rgbd_agent PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(rgbd_agent PUBLIC rgbd_sources rgbd_common
                                         PRIVATE PkgConfig::OPENNI2 opencv_imgproc)
rgbd_set_warnings(rgbd_agent)

# oni_probe: opens a device or an .oni file with OpenNI2Source and prints what
# comes out, to check a camera or a recording by hand.
add_executable(oni_probe oni_probe_main.cpp)
target_link_libraries(oni_probe PRIVATE rgbd_agent CLI11::CLI11)
rgbd_set_warnings(oni_probe)

# rgbd_agent_pipeline: the agent's logic without DDS: configuration, frame
# producer (source -> sharpness -> encode, or a recording passed through),
# pacing, counters and CPU accounting, behind the FrameLink interface.
add_library(rgbd_agent_pipeline
  agent_config.cpp
  agent_runner.cpp
  frame_producer.cpp
)
target_include_directories(rgbd_agent_pipeline PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(rgbd_agent_pipeline PUBLIC rgbd_agent rgbd_codecs rgbd_recording rgbd_sim rgbd_sources
                                                 rgbd_common)
# The default DDS profile file is the checkout's own; --dds-xml overrides it.
target_compile_definitions(rgbd_agent_pipeline
  PRIVATE RGBD_AGENT_DEFAULT_DDS_XML="${PROJECT_SOURCE_DIR}/deploy/dds/one_host.xml")
rgbd_set_warnings(rgbd_agent_pipeline)

# rgbd_agent_dds: the thin DDS link (rgbd/frames, rgbd/end_of_stream,
# agent/status, rgbd/frame_ack) implementing FrameLink.
add_library(rgbd_agent_dds dds_link.cpp)
target_include_directories(rgbd_agent_dds PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(rgbd_agent_dds PUBLIC rgbd_agent_pipeline PRIVATE rgbd_dds rgbd_wire rgbd_idl)
rgbd_set_warnings(rgbd_agent_dds)

# sensor_agent: the robot-side process.
add_executable(sensor_agent agent_main.cpp)
target_link_libraries(sensor_agent PRIVATE rgbd_agent_dds rgbd_agent_pipeline CLI11::CLI11)
rgbd_set_warnings(sensor_agent)
