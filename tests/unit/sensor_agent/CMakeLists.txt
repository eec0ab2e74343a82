# Unit tests of the sensor agent: its sources (OpenNI2 device and .oni file),
# configuration, loop, command line, and the process over DDS.
rgbd_add_test(test_openni2_source
  SOURCES test_openni2_source.cpp
  LIBS rgbd_agent
  LABELS unit QUICK)


# The agent's logic without DDS: configuration, producer, pacing, counters.
rgbd_add_test(agent_config_test SOURCES agent_config_test.cpp LIBS rgbd_agent_pipeline LABELS unit QUICK)
target_compile_definitions(agent_config_test PRIVATE RGBD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
rgbd_add_test(agent_runner_test SOURCES agent_runner_test.cpp LIBS rgbd_agent_pipeline LABELS unit QUICK QUICK_EXCEPT "RecordedPaceGoesOnWithoutTheConsumer")

# The sensor_agent executable's command line (never reaches DDS).
rgbd_add_test(agent_cli_test SOURCES agent_cli_test.cpp LIBS rgbd_agent_pipeline LABELS unit QUICK)
target_compile_definitions(agent_cli_test PRIVATE RGBD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(agent_cli_test sensor_agent)

# sensor_agent streaming to a subscriber in the test over DDS (private domain,
# one_host.xml). Serial: each run moves up to ~200 frames through DDS while
# the agent encodes on the same two cores.
rgbd_add_test(agent_stream_test
  SOURCES agent_stream_test.cpp
  LIBS rgbd_dds rgbd_wire rgbd_idl rgbd_codecs rgbd_sources
  LABELS dds
  SERIAL)
target_compile_definitions(agent_stream_test PRIVATE RGBD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(agent_stream_test sensor_agent)

add_subdirectory(recording)
