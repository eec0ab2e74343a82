rgbd_add_test(common_test SOURCES common_test.cpp robot_description_test.cpp LIBS rgbd_common LABELS unit QUICK)
rgbd_add_test(sharpness_test SOURCES sharpness_test.cpp LIBS rgbd_common rgbd_sim LABELS unit QUICK)
target_compile_definitions(common_test PRIVATE RGBD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# SIGKILL while the writer of every result file rewrites one (fork): the
# file is absent or one complete version, never half of one.
rgbd_add_test(atomic_write_crash_test SOURCES atomic_write_crash_test.cpp LIBS rgbd_common LABELS unit QUICK)

foreach(part codecs dds sources sim)
  add_subdirectory(${part})
endforeach()
