# rgbd_sources: the frame sources both the agent and the offline server read
# (TUM folder reader and writer, prefetching). The synthetic scenes are the
# simulator's library, rgbd_sim (common/sim/).
add_library(rgbd_sources
  prefetching_source.cpp
  tum_folder_source.cpp
  tum_folder_writer.cpp
)
target_link_libraries(rgbd_sources PUBLIC rgbd_common PRIVATE opencv_imgcodecs opencv_imgproc)
rgbd_set_warnings(rgbd_sources)
