#pragma once
// Batch mode: the same pipeline as the service, with no DDS.
//   metaroomd ingest --db FILE [--room R] PATH...   sweep directories (the simulator's format)
//       or PCD/PLY clouds in the map frame with their sensor origin (PCD VIEWPOINT / PLY origin)
//   metaroomd rebuild --db FILE [--room R]          re-process every raw sweep from scratch into
//       new meta-room versions (a new processing generation)
//
// Threading: single-threaded.

#include "daemon/config.hpp"

#include <string>
#include <vector>

namespace metaroom::daemon {

struct BatchResult {
  int stored = 0;          ///< raw sweeps newly stored
  int already_stored = 0;  ///< sweeps that were in the store already (not stored again)
  int processed = 0;       ///< observations committed as processed
  int failed = 0;          ///< inputs rejected or not processed (each logged with its reason)
};

/// `room` ("" = from the sweep) overrides the room of sweep directories; PCD/PLY need it.
/// Throws std::runtime_error for unusable arguments (no such path, PCD without --room).
BatchResult batch_ingest(const DaemonConfig& config, const std::string& db, const std::string& room,
                         const std::vector<std::string>& paths);

/// Re-processes the raw sweeps of `room` ("" = every room) as a new generation.
BatchResult batch_rebuild(const DaemonConfig& config, const std::string& db,
                          const std::string& room);

}  // namespace metaroom::daemon
