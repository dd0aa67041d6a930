# One <module>_test.cpp per module. metaroom_test(NAME SOURCES ... LIBS ...) builds one
# GoogleTest binary and registers its tests with ctest (gtest_discover_tests).
include(GoogleTest)

# RESOURCE_LOCK: tests of one binary that share a DDS domain must not run at the same time
# (ctest -j runs each test in its own process; one test's requests would reach another's service).
function(metaroom_test name)
  cmake_parse_arguments(T "" "TIMEOUT;RESOURCE_LOCK" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    METAROOM_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    METAROOM_BINARY_DIR="${PROJECT_BINARY_DIR}"
    METAROOM_REAL_DATA_DIR="${PROJECT_SOURCE_DIR}/../shared/data/real")
  metaroom_target(${name})
  if(NOT T_TIMEOUT)
    set(T_TIMEOUT 300)
  endif()
  set(lock "")
  if(T_RESOURCE_LOCK)
    set(lock RESOURCE_LOCK ${T_RESOURCE_LOCK})
  endif()
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60
    PROPERTIES TIMEOUT ${T_TIMEOUT} ${lock} LABELS "${T_LABELS}")
endfunction()

metaroom_test(cloud_test SOURCES cloud_test.cpp LIBS metaroom_core)
metaroom_test(config_test SOURCES config_test.cpp LIBS metaroom_daemon_lib)
metaroom_test(proto_test SOURCES proto_test.cpp LIBS metaroom_proto)
metaroom_test(logging_test SOURCES logging_test.cpp LIBS metaroom_daemon_lib)
metaroom_test(metaroomd_cli_test SOURCES metaroomd_cli_test.cpp)
target_compile_definitions(metaroomd_cli_test PRIVATE METAROOMD_PATH="$<TARGET_FILE:metaroomd>")
add_dependencies(metaroomd_cli_test metaroomd)
metaroom_test(time_arg_test SOURCES time_arg_test.cpp LIBS metaroom_client)
# Engineer B: observation, room bounds, registration (issue 4, stages 1-3).
metaroom_test(voxel_grid_test SOURCES voxel_grid_test.cpp LIBS metaroom_core)
metaroom_test(registration_test SOURCES registration_test.cpp LIBS metaroom_core)
metaroom_test(observation_test SOURCES observation_test.cpp LIBS metaroom_core)
metaroom_test(room_bounds_test SOURCES room_bounds_test.cpp LIBS metaroom_core)
metaroom_test(real_data_test SOURCES real_data_test.cpp LIBS metaroom_core LABELS real_data)
# Engineer A: the meta-room update (issue 4, stages 4-8).
metaroom_test(difference_test SOURCES difference_test.cpp LIBS metaroom_core)
metaroom_test(clustering_test SOURCES clustering_test.cpp LIBS metaroom_core)
metaroom_test(ingest_test SOURCES ingest_test.cpp LIBS metaroom_daemon_lib)
metaroom_test(pipeline_test SOURCES pipeline_test.cpp LIBS metaroom_daemon_lib metaroom_sim)
metaroom_test(sweep_semantics_test SOURCES sweep_semantics_test.cpp LIBS metaroom_core)
# Objects over time (issue 7): re-identification, classes, pick-up, change reports, anomalies.
metaroom_test(assignment_test SOURCES assignment_test.cpp LIBS metaroom_core)
metaroom_test(reidentification_test SOURCES reidentification_test.cpp LIBS metaroom_core)
metaroom_test(object_class_test SOURCES object_class_test.cpp LIBS metaroom_core)
metaroom_test(pickup_test SOURCES pickup_test.cpp LIBS metaroom_core)
metaroom_test(change_report_test SOURCES change_report_test.cpp LIBS metaroom_core)
metaroom_test(anomaly_test SOURCES anomaly_test.cpp LIBS metaroom_core)
# storage (issue 5): codec, store, SIGKILL crash test with its child writer.
metaroom_test(codec_test SOURCES codec_test.cpp LIBS metaroom_storage z)
metaroom_test(store_test SOURCES store_test.cpp LIBS metaroom_storage SQLite::SQLite3)
add_executable(store_crash_writer store_crash_writer.cpp)
target_link_libraries(store_crash_writer PRIVATE metaroom_storage)
metaroom_target(store_crash_writer)
metaroom_test(store_crash_test SOURCES store_crash_test.cpp LIBS metaroom_storage TIMEOUT 600)
target_compile_definitions(store_crash_test PRIVATE STORE_CRASH_WRITER="$<TARGET_FILE:store_crash_writer>")
add_dependencies(store_crash_test store_crash_writer)
metaroom_test(sweep_dir_test SOURCES sweep_dir_test.cpp LIBS metaroom_sweep_dir nlohmann_json::nlohmann_json)
metaroom_test(sim_test SOURCES sim_test.cpp LIBS metaroom_sim nlohmann_json::nlohmann_json)
metaroom_test(daemon_integration_test SOURCES daemon_integration_test.cpp
  LIBS metaroom_dds metaroom_daemon_lib metaroom_storage metaroom_ctl_lib TIMEOUT 600 LABELS integration)
target_compile_definitions(daemon_integration_test PRIVATE METAROOMD_PATH="$<TARGET_FILE:metaroomd>")
add_dependencies(daemon_integration_test metaroomd)
# Query API and metaroomctl (issue 8).
metaroom_test(read_model_test SOURCES read_model_test.cpp LIBS metaroom_query)
metaroom_test(query_service_test SOURCES query_service_test.cpp
  LIBS metaroom_query_service metaroom_ctl_lib metaroom_daemon_lib RESOURCE_LOCK dds_domain_212)
metaroom_test(metaroomctl_test SOURCES metaroomctl_test.cpp
  LIBS metaroom_query_service metaroom_ctl_lib metaroom_sweep_dir)
target_compile_definitions(metaroomctl_test PRIVATE METAROOMCTL_PATH="$<TARGET_FILE:metaroomctl>"
                           METAROOMD_PATH="$<TARGET_FILE:metaroomd>")
add_dependencies(metaroomctl_test metaroomctl metaroomd)
metaroom_test(detection_points_test SOURCES detection_points_test.cpp LIBS metaroom_core)
metaroom_test(semi_dynamic_test SOURCES semi_dynamic_test.cpp LIBS metaroom_core metaroom_daemon_lib)
metaroom_test(sequential_registration_test SOURCES sequential_registration_test.cpp LIBS metaroom_core)
metaroom_test(inflight_test SOURCES inflight_test.cpp LIBS metaroom_daemon_lib)
metaroom_test(occlusion_test SOURCES occlusion_test.cpp LIBS metaroom_core)
metaroom_test(dynamic_clusters_test SOURCES dynamic_clusters_test.cpp LIBS metaroom_core)
metaroom_test(sliding_window_test SOURCES sliding_window_test.cpp LIBS metaroom_core)
metaroom_test(metaroom_test SOURCES metaroom_test.cpp LIBS metaroom_core)
metaroom_test(surface_test SOURCES surface_test.cpp LIBS metaroom_core)
metaroom_test(shell_lattice_test SOURCES shell_lattice_test.cpp LIBS metaroom_core)
