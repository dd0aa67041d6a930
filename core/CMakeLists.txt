# metaroom_core: the algorithms. Pure: PCL, Eigen, the standard library; never DDS, SQLite,
# logging sinks or files. PCL is PRIVATE so that its headers never reach our users' compiles.
add_library(metaroom_core
  cloud.cpp
)
target_include_directories(metaroom_core PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(metaroom_core PUBLIC Eigen3::Eigen)
metaroom_target(metaroom_core)
