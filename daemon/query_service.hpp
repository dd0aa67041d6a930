#pragma once
// The DDS query service (docs/dds.md, "Query API"): reads QueryRequest_ samples on
// rt/metaroom/query_requests, answers each with the QueryEngine (client/query_engine.hpp) over a
// read-only store connection, and writes QueryReply_ samples on rt/metaroom/query_replies carrying
// the request's client_id and request_id. Every request gets a reply: bad JSON, unknown kinds,
// unknown rooms or ids and internal errors come back as an error status with a text; a request
// without a client_id is answered with the error addressed to client_id "" (and logged nowhere
// else: the service links no logger). A result carrying a cloud is split into chunks of
// `chunk_bytes` (chunk_index 0..chunk_count-1, results_json in chunk 0 only); results_json over
// `max_results_bytes` is refused with a bad_request error asking for a smaller page.
//
// Threading: start() launches one service thread that owns the store and does all reads and
// writes of DDS samples; stop() (or the destructor) wakes it through a guard condition and joins
// it within one query's time. The daemon-status callback is called on the service thread, so it
// must be thread-safe (read atomics). start/stop are called from one controlling thread.

#include "client/query_engine.hpp"
#include "daemon/dds_entity.hpp"
#include "storage/store.hpp"

#include <atomic>
#include <cstdint>
#include <functional>
#include <thread>

namespace metaroom::daemon {

struct QueryServiceOptions {
  std::size_t chunk_bytes = 1 << 20;         ///< payload bytes per reply sample [bytes]
  std::size_t max_results_bytes = 16 << 20;  ///< results_json larger than this is refused [bytes]
};

class QueryService {
 public:
  /// `domain` must outlive the service. `store` should be a read-only connection
  /// (Store::open_read_only); the service thread becomes its only user.
  QueryService(const dds::Domain& domain, storage::Store store,
               std::function<query::DaemonStatus()> daemon_status = {},
               QueryServiceOptions options = {});
  ~QueryService();
  QueryService(const QueryService&) = delete;
  QueryService& operator=(const QueryService&) = delete;

  void start();
  void stop();
  /// Requests answered so far (for status and tests).
  std::uint64_t served() const { return served_.load(); }

 private:
  void run();
  void answer(const char* client_id, std::uint64_t request_id, const char* kind,
              const char* params_json);

  const dds::Domain& domain_;
  storage::Store store_;
  query::QueryEngine engine_;
  QueryServiceOptions options_;
  dds_entity_t request_topic_ = 0, reply_topic_ = 0;
  dds::Entity reader_, writer_, guard_, waitset_;
  std::thread thread_;
  std::atomic<bool> stop_{false};
  std::atomic<std::uint64_t> served_{0};
};

}  // namespace metaroom::daemon
