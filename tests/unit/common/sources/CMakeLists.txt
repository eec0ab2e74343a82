# Unit tests of the TUM folder source and writer.
rgbd_add_test(test_tum_folder
  SOURCES test_tum_folder.cpp
  LIBS rgbd_sim rgbd_sources opencv_imgcodecs
  LABELS unit QUICK QUICK_EXCEPT "ReadsTheFr1XyzWindow")
