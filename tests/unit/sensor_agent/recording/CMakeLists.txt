# The agent's recording file. rgbd_recording_proto is linked directly so a
# test can write a file by hand from the format description.
rgbd_add_test(recording_test
  SOURCES recording_test.cpp
  LIBS rgbd_recording rgbd_recording_proto rgbd_codecs rgbd_sources
  LABELS agent QUICK)
