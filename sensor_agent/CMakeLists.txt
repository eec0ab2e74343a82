# sensor_agent/: the robot-side sources and process. Builds in every
# configuration, the agent-only one included.
find_package(PkgConfig REQUIRED)
pkg_check_modules(OPENNI2 REQUIRED IMPORTED_TARGET libopenni2)

# rgbd_recording: the agent's recording file (protobuf, idl/proto).
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/recording/CMakeLists.txt)
  add_subdirectory(recording)
endif()

# rgbd_agent: the robot-only parts (OpenNI2 device and .oni file source, sharpness score).
add_library(rgbd_agent
  openni2_source.cpp
  sharpness.cpp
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
