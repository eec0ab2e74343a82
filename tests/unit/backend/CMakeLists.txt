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
