# rgbd_slam_core: the SLAM server's algorithms (no DDS). Ceres stays a
# private dependency: no public header includes it.
set(RGBD_SLAM_BACKEND_SOURCES
  backend.cpp
  depth_noise_model.cpp
  feature_cost.cpp
  graph_optimizer.cpp
  pose_constraint_cost.cpp
)

# The stages before the back-end (DESIGN.md): tracker, map localizer,
# keyframe policy and builder, loop closer; and the pipeline that runs them.
set(RGBD_SLAM_FRONTEND_SOURCES
  dense_alignment.cpp
  depth_sampler.cpp
  descriptor_pose.cpp
  feature_map.cpp
  frame_result.cpp
  keyframe_builder.cpp
  keyframe_policy.cpp
  keypoints.cpp
  loop_closer.cpp
  loop_detector.cpp
  map_frame.cpp
  map_localizer.cpp
  place_recognition.cpp
  pose_refinement.cpp
  rigid_estimation.cpp
  slam_config.cpp
  slam_pipeline.cpp
  tracker.cpp
  tracks.cpp
)

add_library(rgbd_slam_core STATIC ${RGBD_SLAM_BACKEND_SOURCES} ${RGBD_SLAM_FRONTEND_SOURCES})
target_link_libraries(rgbd_slam_core
  PUBLIC rgbd_common Eigen3::Eigen Threads::Threads opencv_core opencv_features2d
  PRIVATE opencv_imgproc opencv_video opencv_calib3d Ceres::ceres)
rgbd_set_warnings(rgbd_slam_core)
