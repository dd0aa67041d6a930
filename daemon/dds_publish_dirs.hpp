#pragma once
// Publishing recorded sweep directories (the simulator's format) over DDS as a robot does:
// `metaroomctl publish SWEEP_DIR...` and `metaroom-sim patrol` both call this.
//
// Threading: one call at a time per process and DDS domain id.

#include "daemon/dds_sweep_publisher.hpp"

#include <filesystem>
#include <functional>
#include <string>
#include <vector>

namespace metaroom::dds {

struct PublishDirsOptions {
  int domain_id = 0;
  std::string config_file;          ///< Cyclone XML ("" = the embedded loopback config)
  std::string robot;                ///< overrides sweep.json's robot when not empty
  double pace = 0.0;                ///< seconds between sweeps (a patrol's driving time) [s]
  double discovery_timeout = 20.0;  ///< wait this long for metaroomd [s]
  PublishOptions publish;
  std::function<void(const std::string&)> progress;  ///< one line per sweep (may be empty)
};

struct PublishDirsResult {
  int sent = 0, stored = 0, rejected = 0, processed = 0, failed = 0, unacked = 0;
  double seconds = 0.0;
  double max_stored_latency = 0.0;  ///< last frame -> stored ack, worst sweep [s]
};

/// Reads each directory (SweepDirError names a bad one) and publishes it, in order. Throws
/// std::runtime_error when no daemon is found within discovery_timeout.
PublishDirsResult publish_sweep_dirs(const std::vector<std::filesystem::path>& dirs,
                                     const PublishDirsOptions& options);

}  // namespace metaroom::dds
