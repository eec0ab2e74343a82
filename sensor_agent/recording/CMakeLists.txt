# rgbd_recording: the agent's recording file (format: idl/proto/
# rgbd_recording.proto). Protobuf stays out of the public header, so users
# link only this library.
add_library(rgbd_recording recording.cpp)
target_include_directories(rgbd_recording PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(rgbd_recording PUBLIC rgbd_codecs rgbd_common
                                     PRIVATE rgbd_recording_proto)
rgbd_set_warnings(rgbd_recording)
