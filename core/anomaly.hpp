#pragma once
// Anomalies (issue 7; the meta-rooms paper's watchman scenario, section I):
//  (a) something static moved or vanished: part of a CONVERGED meta-room is missing from a new
//      observation, and the sensor saw through where it was (every return in those directions
//      lies behind it). Missing clusters whose footprints nearly touch are one part (a shelf's
//      boards), and so are those inside the footprint of one of the meta-room's known objects
//      (a track absorbed into the structure: a desk's two end panels). Points merely hidden or not
//      observed are no evidence. When a cluster of similar box appears elsewhere in the
//      observation, the part "moved", otherwise "vanished".
//  (b) something where it never is: an object (by its track, or by its kind across all tracks)
//      sighted in a room, or a place within a room, where its history gives it low smoothed
//      likelihood: p(room) = (n_room + 1) / (n + 2), p(place | room) = (n_near + 1) / (n_room + 2),
//      checked only with at least min_history sightings to judge from. A kind too rare for that
//      (a new track) is judged by the room: p(kind | room) = (observations with the kind + 1) /
//      (earlier observations + 2) below min_kind_probability is "unusual_kind".
// Each anomaly carries its evidence (numbers and a sentence) for the store and the event.
//
// Threading: pure functions.

#include "core/cloud.hpp"
#include "core/object_class.hpp"
#include "core/params.hpp"
#include "core/reidentification.hpp"
#include "core/track.hpp"

#include <Eigen/Core>

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace metaroom {

struct Anomaly {
  std::string type;  ///< "static_vanished", "static_moved", "unusual_room", "unusual_place",
                     ///< "unusual_kind"
  std::string room;
  std::int64_t track_id = 0;                           ///< (b) the track; 0 for (a)
  std::string kind;                                    ///< detector kind when known
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  ///< where it is (or was, for (a)) [m]
  ObjectBox box;                                       ///< (a) the missing part's box
  std::size_t points = 0;                              ///< (a) missing points [count]
  Eigen::Vector3d moved_to = Eigen::Vector3d::Zero();  ///< (a) "static_moved": new place [m]
  double score = 0.0;  ///< strength [0,1]: (a) seen-through share of the part's observed points,
                       ///< (b) 1 - probability
  double seen_through = 0.0;       ///< (a) share of the part's points seen through [0,1]
  double room_probability = 1.0;   ///< (b) [0,1]; unusual_kind: p(kind | room)
  double place_probability = 1.0;  ///< (b) [0,1]
  int history = 0;                 ///< (b) sightings judged from (unusual_kind: earlier
                                   ///< observations of the room) [count]
  std::string evidence;            ///< one sentence with the numbers
};

struct RemovedStructureInput {
  const PointCloud* metaroom = nullptr;     ///< the meta-room before this update, map frame
  int metaroom_observations = 0;            ///< observations merged into it so far [count]
  const PointCloud* observation = nullptr;  ///< registered, map frame; sensor_origin set
  std::string room;
  /// Footprints of the meta-room's known objects (metaroom_object_boxes()); may be empty.
  /// Missing pieces within part_merge_distance of one footprint are one part.
  std::vector<ObjectBox> object_boxes;
};

struct RemovedStructureResult {
  bool ok = false;
  std::string failure;
  bool converged = false;  ///< false: too young to judge, nothing reported
  std::vector<Anomaly> anomalies;
  std::size_t missing_points = 0;  ///< meta-room points with no observation point near [count]
  std::size_t seen_through = 0;    ///< of those, seen through [count]
  std::size_t hidden = 0;          ///< of those, behind something nearer [count]
  std::size_t unobserved = 0;      ///< of those, in directions without any return [count]
  std::size_t parts = 0;           ///< missing clusters considered [count]
  std::vector<Anomaly> weak;       ///< parts judged and not reported (too little seen through),
                                   ///< with their numbers: what a missed anomaly looked like
  double seconds = 0.0;            ///< [s]
};

/// (a) Parts of a converged meta-room that the observation shows removed.
RemovedStructureResult detect_removed_structure(const RemovedStructureInput& input,
                                                const AnomalyParams& params);

/// The meta-room's object segmentation for (a): the last boxes of `room`'s open tracks whose
/// last sighting was in place as part of the structure (absorbed into the meta-room).
std::vector<ObjectBox> metaroom_object_boxes(const TrackSet& tracks, const std::string& room);

/// One sighting of an object for (b).
struct Sighting {
  std::string room;
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  ///< [m], map frame
};

struct LocationCheck {
  bool anomalous = false;
  std::string type;  ///< "unusual_room" or "unusual_place" when anomalous
  int history = 0;   ///< sightings in the history [count]
  int in_room = 0;   ///< of those, in this room [count]
  int near = 0;      ///< of those, within place_radius [count]
  double room_probability = 1.0;
  double place_probability = 1.0;
};

/// (b) How likely `now` is given `history` (the object's earlier sightings).
LocationCheck check_location(const std::vector<Sighting>& history, const Sighting& now,
                             const AnomalyParams& params);

/// (b) for every view of an observation that re-identification assigned: a known track is judged
/// by its own earlier sightings; a new track with a kind by the sightings of all other tracks of
/// that kind. `tracks` is the set after reidentify().
std::vector<Anomaly> location_anomalies(const TrackSet& tracks, const ReidResult& reid,
                                        const std::string& room, const AnomalyParams& params);

/// The same, and a known track that its history classes dynamic (classify_track with
/// `classes`: comes and goes, moves nearly every time) is judged by its kind like a new track
/// (its own earlier sightings and all other tracks of that kind), or not at all without a kind:
/// such a track's identity across rooms and places is weak (look-alike laptops taken for one
/// another), and a wandering object has no place it never is.
std::vector<Anomaly> location_anomalies(const TrackSet& tracks, const ReidResult& reid,
                                        const std::string& room, const AnomalyParams& params,
                                        const ObjectClassParams& classes);

}  // namespace metaroom
