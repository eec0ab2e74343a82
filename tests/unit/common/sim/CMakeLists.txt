# Unit tests of the simulator (rgbd_sim): synthetic scene and source, the
# walking robot's scenes.
rgbd_add_test(test_synthetic_scene
  SOURCES test_synthetic_scene.cpp test_synthetic_source.cpp
  LIBS rgbd_sim rgbd_sources opencv_features2d opencv_imgproc
  LABELS unit QUICK)
rgbd_add_test(test_walking_scene
  SOURCES test_walking_scene.cpp
  LIBS rgbd_sim rgbd_sources opencv_features2d opencv_imgproc
  LABELS unit QUICK)
