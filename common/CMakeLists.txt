# rgbd_common: what two or more processes share (camera, frames, poses, TUM
# I/O, config, logging, timing). No process-specific code, no DDS.
add_library(rgbd_common
  allocator_tuning.cpp
  camera.cpp
  checksum.cpp
  config.cpp
  file_io.cpp
  keyframe_preview.cpp
  logging.cpp
  map_query.cpp
  map_update.cpp
  robot_description.cpp
  rigid_fit.cpp
  sharpness.cpp
  timing.cpp
  tum_io.cpp
)
target_include_directories(rgbd_common PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(rgbd_common PUBLIC Eigen3::Eigen opencv_core yaml-cpp spdlog::spdlog Threads::Threads
                                  PRIVATE opencv_calib3d opencv_imgproc)
rgbd_set_warnings(rgbd_common)

add_subdirectory(sources)
add_subdirectory(sim)
foreach(part codecs dds)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${part}/CMakeLists.txt)
    add_subdirectory(${part})
  endif()
endforeach()
