# Unit tests of the frame sources: synthetic scene and source, the walking
# robot's scenes, TUM folder writer and reader.
rgbd_add_test(test_synthetic_scene
  SOURCES test_synthetic_scene.cpp test_synthetic_source.cpp
  LIBS rgbd_sim rgbd_sources opencv_features2d opencv_imgproc
  LABELS unit QUICK)
rgbd_add_test(test_walking_scene
  SOURCES test_walking_scene.cpp
  LIBS rgbd_sim rgbd_sources opencv_features2d opencv_imgproc
  LABELS unit QUICK)
rgbd_add_test(test_tum_folder
  SOURCES test_tum_folder.cpp
  LIBS rgbd_sim rgbd_sources opencv_imgcodecs
  LABELS unit QUICK QUICK_EXCEPT "ReadsTheFr1XyzWindow")
