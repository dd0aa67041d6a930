#pragma once
// Where metaroomctl's answers come from: the daemon over DDS (QueryClient, query_client.hpp) or a
// database opened read-only (`--db FILE`). Both answer the same kinds with the same JSON, because
// the daemon's query service runs the same QueryEngine (query_engine.hpp).
//
// Threading: a Backend is used from one thread.

#include "client/query_engine.hpp"

#include <memory>
#include <string>

namespace metaroom::client {

class Backend {
 public:
  virtual ~Backend() = default;
  /// Runs one query; errors come back in the result (status + text), never as exceptions,
  /// except an unreachable daemon (BackendUnavailable).
  virtual query::QueryResult query(const std::string& kind, const nlohmann::json& params) = 0;
};

/// The daemon did not answer (no daemon on the domain, or a timeout).
class BackendUnavailable : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Reads `path` with SQLite's read-only open (never writes; safe while the daemon writes).
/// Throws storage::StoreError when the file is missing or not a current metaroom store.
std::unique_ptr<Backend> open_db_backend(const std::string& path);

}  // namespace metaroom::client
