#pragma once
// The processing pipeline of one stored sweep (DESIGN.md data flow):
//   raw sweep (store) -> core build_observation -> meta-room update -> one store transaction
//   (observation, meta-room version, objects, outbox events) -> outcome for the caller, who
//   publishes the events and sends the `processed` ack.
// The same code serves the DDS service, `metaroomd ingest` (batch) and `metaroomd rebuild`.
// It has no DDS in it.
//
// Per observation (pipeline.cpp reads in this order): load the room's state from the store
// (room_state.hpp) -> update_metaroom (paper IV: initialise, or register, difference, cluster,
// occlusion, apply, sliding window, dynamic clusters) -> the dynamic clusters become objects with
// box features and a pick-up probability -> anomaly (a), removed structure -> re-identification
// against the site's tracks, classes from the tracks' histories, anomaly (b), unusual places ->
// ONE commit (observation, new version, objects, tracks, anomalies, events).
//
// Threading: a Pipeline object is used by one thread at a time; give every worker its own, with
// its own Store, and one TrackCache shared by all (track_cache.hpp has its lock rule). Two
// workers must never process the same room at once (RoomQueue guarantees that), since each reads
// the room's latest version and writes the next one.

#include "core/metaroom.hpp"
#include "core/observation.hpp"
#include "core/params.hpp"
#include "core/semantic_classes.hpp"
#include "core/sweep_semantics.hpp"
#include "daemon/track_cache.hpp"
#include "storage/store.hpp"

#include <nlohmann/json.hpp>

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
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
  std::size_t anomalies = 0;
  std::size_t detected_objects = 0;  ///< objects of the frames' detections (issue 9)
  bool moving_sequence = false;      ///< registered frame to frame first (its report is in the
                                     ///< observation's timings, "sequence_registration")
  std::size_t new_tracks = 0;
  bool registered = false;  ///< registered to the meta-room (or initialised it)
  std::string update_note;  ///< why the meta-room was left untouched (observation still kept)
  std::string state_note;   ///< what of the room's stored state was not restored (LoadedRoom)
  /// How the version was published (PublishParams::incremental): "incremental (R of N points
  /// fitted again, C changed)", or "full" and why (first publication of this worker, a restart,
  /// too many changes); empty when no version was published.
  std::string publish_path;
  std::vector<storage::Id> event_ids;  ///< outbox rows written in the same transaction
  std::vector<storage::Id> track_ids;  ///< tracks the commit wrote (the query read model's
                                       ///< refresh re-reads them)
  double seconds_observation = 0.0;
  double seconds_update = 0.0;
  double seconds_total = 0.0;
};

/// The rooms' last publications (published_cloud_incremental), shared by a process's workers
/// so that a room's next version starts from its last one whichever worker published it. At most
/// kKept rooms (~24 bytes a point each), the least recently published dropped first. Memory
/// only: after a restart the first publication of each room is full. Thread-safe; a room taken
/// by one worker is absent for another (which then publishes in full: the same cloud).
class PublicationCache {
 public:
  static constexpr std::size_t kKept = 4;
  /// The room's last publication, moved out (empty when none).
  Publication take(storage::Id room);
  /// Keeps `p` as the room's last publication.
  void put(storage::Id room, Publication p);

 private:
  std::mutex mutex_;
  std::map<storage::Id, Publication> rooms_;
  std::vector<storage::Id> order_;  // least recently published first
};

class Pipeline {
 public:
  /// `generation` 0 is the live run; `rebuild` uses a new generation and `fresh_start`, so each
  /// room's first re-processed observation starts the meta-room anew (as a new version).
  /// `tracks` is the site's track cache shared by all workers; null: a private one. The same for
  /// `publications` (the rooms' last publications).
  Pipeline(CoreParams params, int generation = 0, bool fresh_start = false,
           std::shared_ptr<TrackCache> tracks = nullptr,
           std::shared_ptr<PublicationCache> publications = nullptr);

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
                         const std::vector<DetectedObject>& detected, double seconds_observation,
                         const std::function<bool()>& cancelled,
                         const nlohmann::json& sequence = nlohmann::json());

  CoreParams params_;
  SemanticClasses classes_;  ///< from params_.semantic_classes (validated by the config)
  std::shared_ptr<TrackCache> tracks_;
  int generation_;
  bool fresh_start_;
  std::set<storage::Id> started_rooms_;  // fresh_start: rooms already begun in this run
  /// The rooms' last publications, which the next one of each room starts from
  /// (published_cloud_incremental); a stale entry only changes more points, so the published
  /// cloud is the same either way.
  std::shared_ptr<PublicationCache> publications_;
};

/// Thrown when processing was abandoned because `cancelled` turned true.
struct Cancelled : std::runtime_error {
  Cancelled() : std::runtime_error("processing abandoned (shutting down)") {}
};

}  // namespace metaroom::daemon
