#pragma once
// The processing pipeline of one stored sweep (DESIGN.md data flow):
//   raw sweep (store) -> core build_observation -> meta-room update -> one store transaction
//   (observation, meta-room version, objects, outbox events) -> outcome for the caller, who
//   publishes the events and sends the `processed` ack.
// The same code serves the DDS service, `metaroomd ingest` (batch) and `metaroomd rebuild`.
// It has no DDS in it.
//
// Meta-room update: the paper initialises the meta-room with the first observation (version 1).
// Later observations are registered and stored; the meta-room update of later observations
// (Algorithm 1, core/metaroom.hpp) is called here once it is in the tree (see pipeline.cpp).
//
// Threading: a Pipeline object is used by one thread at a time (it holds no shared state; give
// every worker its own, with its own Store). Two workers must never process the same room at
// once (RoomQueue guarantees that), since each reads the room's latest version and writes the
// next one.

#include "core/observation.hpp"
#include "core/params.hpp"
#include "storage/store.hpp"

#include <cstdint>
#include <functional>
#include <set>
#include <string>
#include <vector>

namespace metaroom::daemon {

struct PipelineOutcome {
  bool processed = false;  ///< an observation was committed with status processed
  std::string failure;     ///< why not (the observation is then stored as rejected)
  storage::Id observation_id = 0;
  int metaroom_version = 0;  ///< the room's version after this observation (0: none yet)
  int previous_version = 0;
  int points_added = 0;
  int points_removed = 0;
  std::size_t metaroom_points = 0;
  std::size_t objects = 0;
  std::vector<storage::Id> event_ids;  ///< outbox rows written in the same transaction
  double seconds_observation = 0.0;
  double seconds_update = 0.0;
  double seconds_total = 0.0;
};

class Pipeline {
 public:
  /// `generation` 0 is the live run; `rebuild` uses a new generation and `fresh_start`, so each
  /// room's first re-processed observation starts the meta-room anew (as a new version).
  Pipeline(CoreParams params, int generation = 0, bool fresh_start = false)
      : params_(std::move(params)), generation_(generation), fresh_start_(fresh_start) {}

  /// Processes stored sweep `sweep_row_id`. `cancelled` is polled between stages: when it turns
  /// true the work is abandoned before the transaction (nothing is written; the sweep stays
  /// pending and is processed after a restart). Throws StoreError/SqliteError on store failures
  /// and std::runtime_error when the sweep does not exist.
  PipelineOutcome process_sweep(storage::Store& store, storage::Id sweep_row_id,
                                const std::function<bool()>& cancelled = {});

  /// Processes a cloud already in the map frame (a PCD/PLY import with a sensor origin) as an
  /// observation of `room`, with no raw sweep.
  PipelineOutcome process_cloud(storage::Store& store, const std::string& room,
                                const PointCloud& cloud_map, std::int64_t stamp_ns);

  /// Stores sweep `sweep_row_id` as a rejected observation with `reason` (it is then no longer
  /// pending), without running the core.
  PipelineOutcome reject_sweep(storage::Store& store, storage::Id sweep_row_id,
                               const std::string& reason);

  int generation() const { return generation_; }

 private:
  PipelineOutcome finish(storage::Store& store, storage::Id room_id, const std::string& room,
                         const std::string& robot, const std::string& sweep_uid,
                         storage::Id sweep_row_id, const ObservationResult& built,
                         double seconds_observation, const std::function<bool()>& cancelled);

  CoreParams params_;
  int generation_;
  bool fresh_start_;
  std::set<storage::Id> started_rooms_;  // fresh_start: rooms already begun in this run
};

/// Thrown when processing was abandoned because `cancelled` turned true.
struct Cancelled : std::runtime_error {
  Cancelled() : std::runtime_error("processing abandoned (shutting down)") {}
};

}  // namespace metaroom::daemon
