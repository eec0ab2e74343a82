rgbd_add_test(codecs_test
  SOURCES codec_round_trip_test.cpp codec_corrupt_input_test.cpp encoded_frame_test.cpp
  LIBS rgbd_codecs rgbd_sources opencv_imgcodecs opencv_imgproc Threads::Threads
  LABELS unit QUICK QUICK_EXCEPT "Fr1FramesAreExact|OnFr1")
