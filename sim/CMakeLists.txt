# metaroom_sweep_dir: reader and writer of the sweep directory format (docs/formats.md). Small on
# purpose: the daemon's batch mode, metaroomctl, tests and benchmarks link it to read sweeps.
add_library(metaroom_sweep_dir sweep_dir.cpp)
target_link_libraries(metaroom_sweep_dir PUBLIC metaroom_core PRIVATE nlohmann_json::nlohmann_json)
metaroom_target(metaroom_sweep_dir)

# metaroom_sim: scenes, analytic ray casting, the sensor model, scenarios, pictures.
add_library(metaroom_sim
  scene.cpp
  raycast.cpp
  sensor.cpp
  scenarios.cpp
  picture.cpp
)
target_link_libraries(metaroom_sim PUBLIC metaroom_sweep_dir metaroom_core
  PRIVATE nlohmann_json::nlohmann_json)
metaroom_target(metaroom_sim)

add_executable(metaroom-sim main.cpp commands.cpp patrol.cpp)
target_link_libraries(metaroom-sim PRIVATE metaroom_sim metaroom_dds CLI11::CLI11)  # patrol: DDS
metaroom_target(metaroom-sim)
