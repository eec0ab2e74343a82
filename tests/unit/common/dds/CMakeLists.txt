# DDS tests: private domain per test, one host only (deploy/dds/one_host.xml).
add_executable(dds_echo dds_echo_main.cpp)
target_link_libraries(dds_echo PRIVATE rgbd_dds rgbd_idl)
target_include_directories(dds_echo PRIVATE ${PROJECT_SOURCE_DIR})
set_target_properties(dds_echo PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tests)
rgbd_set_warnings(dds_echo)

# Serial: each test streams ~150 MB; two of them at once on two cores (with
# the rest of the suite) starve the reliable writers into their timeouts.
rgbd_add_test(dds_test SOURCES dds_test.cpp shm_cleanup_test.cpp test_loss_test.cpp
              LIBS rgbd_dds rgbd_idl LABELS dds SERIAL)
target_compile_definitions(dds_test PRIVATE RGBD_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                            RGBD_DDS_ECHO="$<TARGET_FILE:dds_echo>")
add_dependencies(dds_test dds_echo)

# The conversions of the shared topics (rgbd_wire) and the checked sample type.
rgbd_add_test(wire_messages_test SOURCES messages_test.cpp map_messages_test.cpp
                                     map_query_messages_test.cpp checked_type_test.cpp
  LIBS rgbd_wire
  LABELS wire QUICK)
