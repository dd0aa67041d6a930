# metaroom_storage: the SQLite observation store (schema, migrations, cloud/frame codecs, typed
# access). Depends on core types, SQLite, zstd and zlib (CRC-32); never on DDS or the daemon.
find_package(ZLIB REQUIRED)
add_library(metaroom_storage
  sqlite.cpp
  schema.cpp
  cloud_codec.cpp
  frame_codec.cpp
  point_set.cpp
  store.cpp
)
target_include_directories(metaroom_storage PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(metaroom_storage PUBLIC metaroom_core SQLite::SQLite3
                      PRIVATE PkgConfig::ZSTD ZLIB::ZLIB)
metaroom_target(metaroom_storage)
