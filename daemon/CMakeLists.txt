# metaroom_daemon_lib: config, logging, ingest, pipeline, query service (everything but main);
# metaroomd: the executable.
add_library(metaroom_daemon_lib
  config.cpp
  logging.cpp
)
target_include_directories(metaroom_daemon_lib PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(metaroom_daemon_lib
  PUBLIC metaroom_core spdlog::spdlog
  PRIVATE tomlplusplus::tomlplusplus)
metaroom_target(metaroom_daemon_lib)

add_executable(metaroomd main.cpp)
target_link_libraries(metaroomd PRIVATE metaroom_daemon_lib CLI11::CLI11)
metaroom_target(metaroomd)
