# metaroom_core: the algorithms. Pure: PCL, Eigen, the standard library; never DDS, SQLite,
# logging sinks or files. PCL is linked PUBLIC for the adapters, but core headers other than
# pcl_adapters.hpp must not include PCL, so that PCL headers only reach the .cpp files that ask.
add_library(metaroom_core
  cloud.cpp
  pcl_adapters.cpp
  pcl_normals.cpp
  observation.cpp
  registration.cpp
  room_bounds.cpp
  voxel_grid.cpp
  semantic_classes.cpp
  detection_points.cpp
  semi_dynamic.cpp
  sweep_semantics.cpp
  sequential_registration.cpp
  sorted_grid.cpp
  difference.cpp
  clustering.cpp
  anomaly.cpp
  change_report.cpp
  assignment.cpp
  track.cpp
  object_class.cpp
  pickup.cpp
  reidentification.cpp
  occlusion.cpp
  oriented_box.cpp
  dynamic_clusters.cpp
  vfh.cpp
  sliding_window.cpp
  surface.cpp
  shell_lattice.cpp
  metaroom.cpp
)
target_include_directories(metaroom_core PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(metaroom_core PUBLIC Eigen3::Eigen ${PCL_LIBRARIES})
target_include_directories(metaroom_core SYSTEM PUBLIC ${PCL_INCLUDE_DIRS})
target_compile_definitions(metaroom_core PUBLIC ${PCL_DEFINITIONS})
metaroom_target(metaroom_core)
