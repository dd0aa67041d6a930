#pragma once
// The store's schema: version 1 and the forward migrations after it. `migrate()` brings a
// database to kSchemaVersion inside one transaction per step, refuses a database written by a
// newer build, and refuses a file that is some other application's SQLite database.

#include "storage/sqlite.hpp"

#include <stdexcept>
#include <string>

namespace metaroom::storage {

/// Errors of the store that are not SQLite's: bad input, unknown ids, schema problems.
class StoreError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// The schema version this build writes.
constexpr int kSchemaVersion = 5;
/// PRAGMA application_id of a metaroom store ("MRST").
constexpr int kApplicationId = 0x4d525354;

/// Version recorded in the database (0: empty database, no schema yet).
/// Throws StoreError for a non-empty database that is not a metaroom store.
int schema_version(Database& db);

/// Creates (on an empty database) or migrates the schema up to `target` (default: current).
/// Throws StoreError when the database's version is newer than this build knows.
void migrate(Database& db, int target = kSchemaVersion);

/// Checks a read-only connection: the schema must be exactly kSchemaVersion. Throws StoreError
/// with a clear message otherwise (older: open it read-write once to migrate; newer: upgrade).
void require_current_schema(Database& db);

}  // namespace metaroom::storage
