# metaroom_client: the client library (argument parsing, DDS query client) and metaroomctl.
add_library(metaroom_client time_arg.cpp)
target_include_directories(metaroom_client PUBLIC ${PROJECT_SOURCE_DIR})
metaroom_target(metaroom_client)
