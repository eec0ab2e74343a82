# rgbd_dds: participant from an XML profile and RAII publisher/subscriber per
# topic. The only library besides rgbd_idl that includes Fast DDS headers.
find_package(fastcdr REQUIRED)
find_package(fastrtps 2.9 REQUIRED)

add_library(rgbd_dds
  endpoint_core.cpp
  first_string_filter.cpp
  participant.cpp
  shm_cleanup.cpp
)
target_include_directories(rgbd_dds PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(rgbd_dds PUBLIC rgbd_common fastrtps fastcdr)
rgbd_set_warnings(rgbd_dds)

# rgbd_wire: ToMsg/FromMsg of the topics every process shares (frames,
# status, SLAM outputs, map updates, map queries). Plain conversions; the
# algorithms see only the plain types.
add_library(rgbd_wire
  frame_messages.cpp
  map_messages.cpp
  map_query_messages.cpp
  slam_messages.cpp
)
target_include_directories(rgbd_wire PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(rgbd_wire PUBLIC rgbd_idl rgbd_codecs rgbd_common)
rgbd_set_warnings(rgbd_wire)
