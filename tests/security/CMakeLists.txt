# DDS Security of the pipeline (deploy/security/): real processes on DDS
# domain 228, one host. Needs openssl (skipped without it) and the
# executables sensor_agent, slam_server, map_server, map_query, slam_eval
# (synth_rgbd for the ground-truth comparison). About 75 s, mostly waiting.
add_test(NAME dds_security
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/security_test.sh ${PROJECT_SOURCE_DIR}
                 ${CMAKE_RUNTIME_OUTPUT_DIRECTORY})
# Not serial: most of its time is the negative cases' waits for a match that
# never comes (about 60 s), which other tests may use; a high COST starts it
# first so that it is not the last one running.
set_tests_properties(dds_security PROPERTIES LABELS "security" COST 1000
                                             SKIP_RETURN_CODE 77 TIMEOUT 300)
