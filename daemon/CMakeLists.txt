# metaroom_dds: the DDS plumbing shared by metaroomd, metaroomctl and metaroom-sim (RAII
#   wrappers, QoS, the embedded loopback config, SweepFrame/SweepAck conversion). No storage.
# metaroom_config: the TOML config and its overrides (also the accuracy harness's --set);
# metaroom_daemon_lib: logging, ingest, pipeline (everything but main);
# metaroomd: the executable.
file(READ "${PROJECT_SOURCE_DIR}/config/cyclonedds.xml" CYCLONE_XML)
configure_file(dds_config.cpp.in "${CMAKE_CURRENT_BINARY_DIR}/dds_config.cpp" @ONLY)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS
             "${PROJECT_SOURCE_DIR}/config/cyclonedds.xml")

add_library(metaroom_dds
  dds_entity.cpp
  dds_sweep_frame.cpp
  dds_sweep_publisher.cpp
  dds_publish_dirs.cpp
  "${CMAKE_CURRENT_BINARY_DIR}/dds_config.cpp"
)
target_include_directories(metaroom_dds PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(metaroom_dds PUBLIC metaroom_proto metaroom_core CycloneDDS::ddsc
                      PRIVATE metaroom_sweep_dir)
metaroom_target(metaroom_dds)

add_library(metaroom_config config.cpp)
target_include_directories(metaroom_config PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(metaroom_config PUBLIC metaroom_core PRIVATE tomlplusplus::tomlplusplus)
metaroom_target(metaroom_config)

add_library(metaroom_daemon_lib
  logging.cpp
  ingest_validate.cpp
  ingest_assembler.cpp
  room_queue.cpp
  inflight.cpp
  events.cpp
  event_publisher.cpp
  pipeline.cpp
  pickup_store.cpp
  room_state.cpp
  track_cache.cpp
  service.cpp
  batch.cpp
)
target_include_directories(metaroom_daemon_lib PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(metaroom_daemon_lib
  PUBLIC metaroom_core metaroom_config metaroom_dds metaroom_storage spdlog::spdlog nlohmann_json::nlohmann_json
  PRIVATE metaroom_query_service metaroom_sweep_dir nlohmann_json::nlohmann_json
          PkgConfig::SYSTEMD ${PCL_LIBRARIES})
metaroom_target(metaroom_daemon_lib)

add_executable(metaroomd main.cpp)
target_link_libraries(metaroomd PRIVATE metaroom_daemon_lib CLI11::CLI11)
metaroom_target(metaroomd)
