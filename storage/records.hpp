#pragma once
// The records the store keeps. The daemon maps core results onto these; storage never calls
// core algorithms. Frames: every position is in the map frame unless its name says otherwise
// (`T_map_observation` maps observation-frame points into the map). Units: metres, radians;
// times are integer nanoseconds since the Unix epoch (UTC). Database row ids are int64; 0 means
// "none" / "not yet stored".

#include "core/cloud.hpp"
#include "core/sweep.hpp"

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace metaroom::storage {

using Id = std::int64_t;

/// Oriented bounding box in the map frame.
struct OrientedBox {
  Eigen::Vector3d center = Eigen::Vector3d::Zero();              ///< [m]
  Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();  ///< box axes in the map
  Eigen::Vector3d extents = Eigen::Vector3d::Zero();             ///< full side lengths [m]
};

struct RobotRecord {
  Id id = 0;
  std::string name;
  std::int64_t first_seen_ns = 0;
};

/// A room is a waypoint. `bounds` holds the room's bounding primitives once known, as an opaque
/// document written by the daemon (JSON by convention); empty until then.
struct RoomRecord {
  Id id = 0;
  std::string waypoint;  ///< waypoint / room id as robots send it (unique)
  std::string name;      ///< human-readable name (optional)
  std::string bounds;    ///< bounding primitives (JSON), empty when unknown
  std::int64_t created_ns = 0;
  std::int64_t updated_ns = 0;
};

/// A raw sweep as received. `frames` use the core types, so a sweep can be rebuilt exactly
/// (positions at the frame codec's 0.1 mm quantum).
struct SweepRecord {
  Id id = 0;
  Id room_id = 0;
  Id robot_id = 0;
  std::int64_t received_ns = 0;
  Sweep sweep;                 ///< room, robot, sweep_id, start_ns, frames
  bool frames_pruned = false;  ///< retention removed the frame data (poses etc. kept)
};

/// Outcome of storing a raw sweep.
struct StoreSweepResult {
  Id sweep_id = 0;
  bool inserted = false;  ///< false: (robot, sweep_id) already stored; nothing was written
};

/// Summary of a stored sweep (listing without loading frames).
struct SweepInfo {
  Id id = 0;
  Id room_id = 0;
  std::string room;
  std::string robot;
  std::string sweep_id;
  std::int64_t start_ns = 0;
  std::int64_t received_ns = 0;
  int frame_count = 0;
};

enum class ObservationStatus : int { received = 0, processed = 1, rejected = 2 };

/// Registration of the observation to the meta-room.
struct RegistrationRecord {
  bool converged = false;
  double fitness = 0.0;  ///< method-specific residual [m^2]
  int iterations = 0;
  Eigen::Isometry3d T_map_observation = Eigen::Isometry3d::Identity();
};

struct ObservationRecord {
  Id id = 0;
  Id room_id = 0;
  Id sweep_id = 0;     ///< raw sweep it came from (0: none, e.g. a PCD import)
  int generation = 0;  ///< processing run; `rebuild` re-processes with a new generation
  std::int64_t stamp_ns = 0;
  ObservationStatus status = ObservationStatus::processed;
  std::string reason;  ///< why it was rejected (empty otherwise)
  PointCloud cloud;    ///< registered room cloud, map frame (may be empty when rejected)
  Eigen::Vector3f sensor_origin = Eigen::Vector3f::Zero();  ///< map frame [m]
  RegistrationRecord registration;
  std::string timings;         ///< stage timings (JSON by convention, seconds)
  bool cloud_thinned = false;  ///< retention thinned the stored cloud
  int point_count = 0;         ///< points stored (filled on read)
};

/// A meta-room version as listed in a room's history (no points).
struct MetaroomVersionInfo {
  Id id = 0;
  Id room_id = 0;
  int version = 0;        ///< 1, 2, ... per room
  Id parent_id = 0;       ///< previous version (0 for the first)
  Id observation_id = 0;  ///< the observation that caused it (0: none)
  std::int64_t created_ns = 0;
  int points_added = 0;
  int points_removed = 0;
  int point_count = 0;            ///< points in this version
  bool snapshot = false;          ///< stored as a full snapshot (else as a delta)
  bool converged = false;         ///< the core's convergence flag at this version
  std::int64_t stored_bytes = 0;  ///< bytes this version costs on disk (blobs)
};

/// The meta-room's shell layer as the core keeps it (docs/metaroom.md "Shell layer"): one sample
/// per cube seen so far with its observation count, and whether it is published. Stored apart
/// from the versions (table metaroom_layers, one row per room, replaced with every version) so
/// that an update after a restart resumes with the same counts.
struct ShellLayerRecord {
  int version = 0;        ///< the meta-room version this state belongs to (set by the store)
  double voxel = 0.0;     ///< cube side [m]
  PointCloud candidates;  ///< one sample per cube, in the order first seen, map frame
  std::vector<std::uint32_t> seen;    ///< per candidate: observations with a sample in its cube
  std::vector<std::uint8_t> entered;  ///< per candidate: 1 when published (in the version)
};

/// The meta-room's raw core as the update keeps it, stored apart from the version when the
/// version holds a published (denoised) meta-room instead (PublishParams; table metaroom_cores,
/// one row per room, replaced with every version).
struct MetaroomCoreRecord {
  int version = 0;     ///< the meta-room version this core belongs to (set by the store)
  bool apart = false;  ///< false: the version itself is the core (nothing stored apart)
  PointCloud cloud;    ///< the core at the store's quantum (key order) when apart, map frame
};

/// A new meta-room version: the full cloud after the update. The store computes the delta
/// (added / removed points at the quantum) against the room's previous version.
struct MetaroomUpdate {
  PointCloud cloud;  ///< the meta-room after this update as published, map frame
  bool converged = false;
  std::optional<ShellLayerRecord> layer = std::nullopt;  ///< replaces the room's stored layer
  /// The raw core when `cloud` is not core + layer (a denoised published meta-room); nullopt:
  /// the version is the core. Replaces the room's stored core row either way.
  std::optional<PointCloud> core = std::nullopt;
};

enum class ObjectClass : int { unknown = 0, static_ = 1, semi_dynamic = 2, dynamic = 3 };

struct ObjectRecord {
  Id id = 0;
  Id observation_id = 0;
  Id room_id = 0;
  Id track_id = 0;  ///< 0 until assigned
  std::int64_t stamp_ns = 0;
  PointCloud cloud;                                    ///< object points, map frame
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();  ///< [m]
  OrientedBox box;
  std::vector<double> features;  ///< e.g. the ten box features, descriptors
  ObjectClass object_class = ObjectClass::unknown;
  std::string kind;                  ///< detector class name ("chair"), may be empty
  double pickup_probability = -1.0;  ///< [0, 1], -1 when not computed
  double class_confidence = 0.0;
  double match_score = 0.0;  ///< re-identification score against its track
  int point_count = 0;
};

enum class TrackState : int { open = 0, closed = 1 };

struct TrackRecord {
  Id id = 0;
  Id room_id = 0;  ///< home room (where first seen)
  ObjectClass object_class = ObjectClass::unknown;
  std::string kind;
  TrackState state = TrackState::open;
  std::int64_t first_seen_ns = 0;
  std::int64_t last_seen_ns = 0;
  int times_seen = 0;
  int times_moved = 0;
  PointCloud model;  ///< the track's "meta-object" model, map frame (optional)
};

struct TrajectoryPoint {
  Id track_id = 0;
  Id object_id = 0;
  Id room_id = 0;
  std::int64_t stamp_ns = 0;
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();  ///< map frame [m]
  OrientedBox box;
};

/// Stored as an integer; 4 was added in schema 3's lifetime without a migration (older stores hold
/// vanished static objects as 1).
enum class AnomalyKind : int {
  static_moved = 1,
  unexpected_object = 2,
  other = 3,
  static_vanished = 4
};

struct AnomalyRecord {
  Id id = 0;
  Id room_id = 0;
  Id observation_id = 0;
  Id object_id = 0;  ///< 0 when not about one object
  Id track_id = 0;
  AnomalyKind kind = AnomalyKind::other;
  std::int64_t stamp_ns = 0;
  double score = 0.0;  ///< strength of the evidence (e.g. 1 - likelihood)
  std::string description;
  std::string evidence;  ///< JSON by convention
};

struct LabelRecord {
  Id id = 0;
  Id object_id = 0;
  std::string label;   ///< e.g. "pickup", "leave"
  std::string source;  ///< who gave it ("metaroomctl", "dataset")
  std::int64_t created_ns = 0;
};

/// A trained classifier model (the object-identification paper's logistic regression).
struct ModelRecord {
  Id id = 0;
  std::string name;  ///< e.g. "pickup"
  int version = 0;   ///< 1, 2, ... per name (assigned by the store)
  std::int64_t created_ns = 0;
  std::vector<double> parameters;
  double loocv_accuracy = 0.0;
  int sample_count = 0;
};

/// An event to publish; kept until marked published, so none is lost across a restart.
struct OutboxEvent {
  Id id = 0;
  std::string topic;                  ///< e.g. "ObservationProcessed"
  std::vector<std::uint8_t> payload;  ///< serialized by the daemon
  std::int64_t created_ns = 0;
  std::int64_t published_ns = 0;  ///< 0 while pending
};

/// A track's update in one observation commit.
struct TrackUpdate {
  TrackRecord track;                        ///< id 0 creates a new track; else updates that track
  std::vector<std::size_t> object_indices;  ///< indices into ObservationCommit::objects that
                                            ///< belong to it (each gets a trajectory point)
  bool store_model = false;                 ///< write `track.model` (else the stored model is kept)
};

struct ObservationCommitResult;

/// Everything one processed observation writes, committed all-or-nothing.
struct ObservationCommit {
  ObservationRecord observation;
  std::optional<MetaroomUpdate> metaroom;  ///< new meta-room version, if any
  std::vector<ObjectRecord> objects;
  std::vector<TrackUpdate> tracks;
  std::vector<AnomalyRecord> anomalies;    ///< object_id may be set via anomaly_object_index
  std::vector<long> anomaly_object_index;  ///< per anomaly: index into objects or -1 (optional)
  std::vector<OutboxEvent> events;
  /// Events that must name the rows this commit creates (object, track, anomaly ids): called
  /// inside the transaction once those ids are known, before the outbox rows are written; what
  /// it returns is written after `events`. A throw aborts the whole commit.
  std::function<std::vector<OutboxEvent>(const ObservationCommitResult&)> make_events;
};

struct ObservationCommitResult {
  Id observation_id = 0;
  Id version_id = 0;  ///< 0 when no version was written
  int version = 0;
  int points_added = 0;
  int points_removed = 0;
  std::vector<Id> object_ids;
  std::vector<Id> track_ids;  ///< per TrackUpdate
  std::vector<Id> anomaly_ids;
  std::vector<Id> event_ids;
};

/// Filters for object listings. Zero / empty fields do not filter.
struct ObjectQuery {
  Id room_id = 0;
  Id track_id = 0;
  Id observation_id = 0;
  std::int64_t from_ns = 0;
  std::int64_t to_ns = 0;  ///< exclusive; 0: no upper bound
  std::optional<ObjectClass> object_class;
  std::string kind;
  int limit = 1000;
  Id after_id = 0;  ///< paging: ids greater than this
  bool with_points = false;
};

struct RetentionPolicy {
  double keep_raw_frames_days = 30.0;    ///< frame data of older sweeps is dropped [days]
  double thin_observations_days = 90.0;  ///< older observation clouds are thinned [days]
  double thin_voxel = 0.05;              ///< thinning voxel [m]
  int batch = 50;                        ///< rows per short transaction
};

struct RetentionResult {
  int frames_pruned = 0;
  int observations_thinned = 0;
  std::int64_t bytes_freed = 0;  ///< blob bytes removed (pages are reused; VACUUM shrinks)
};

}  // namespace metaroom::storage
