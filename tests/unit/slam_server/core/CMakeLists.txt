rgbd_add_test(slam_core_test
  SOURCES rigid_estimation_test.cpp pose_refinement_test.cpp guided_matching_test.cpp
          slam_config_test.cpp tracking_loss_test.cpp revisit_test.cpp
          place_recognition_test.cpp blur_gating_test.cpp loop_closure_test.cpp
  LIBS rgbd_slam_core rgbd_sim rgbd_sources rgbd_trajectory_eval
  LABELS unit QUICK QUICK_EXCEPT "^(LoopClosure|BlurGating|Revisit|PlaceRecognition|TrackingLoss)[.]")
target_compile_definitions(slam_core_test PRIVATE RGBD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# The stages of the pipeline, each on plain data (no pipeline around it).
rgbd_add_test(slam_stages_test
  SOURCES tracker_test.cpp map_localizer_test.cpp keyframe_policy_test.cpp
          keyframe_builder_test.cpp loop_closer_test.cpp dense_alignment_test.cpp
          map_frame_test.cpp
  LIBS rgbd_slam_core rgbd_sim rgbd_sources
  LABELS unit QUICK)
target_compile_definitions(slam_stages_test PRIVATE RGBD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# Back-end unit tests (cost functors, depth noise, optimizer, Backend).
rgbd_add_test(backend_tests
  SOURCES
    backend_test.cpp
    cost_functor_test.cpp
    depth_noise_model_test.cpp
    graph_optimizer_test.cpp
  LIBS rgbd_slam_core Ceres::ceres
  LABELS unit QUICK)

# A few seconds: solve time at 200 keyframes / 5000 points.
rgbd_add_test(backend_scale_tests
  SOURCES scale_test.cpp
  LIBS rgbd_slam_core
  LABELS unit)
