#pragma once
// An object's class from its track's history (the semi-dynamic paper's three classes, learned
// instead of looked up). The rule, in order (docs/objects.md):
//   1. fewer than min_visits observations of its room: the prior of its detector kind when the
//      kind is in one of the kind lists, otherwise unknown;
//   2. presence rate (sightings / visits) below dynamic_presence: dynamic (comes and goes);
//   3. never moved and either present at least static_presence or of a static kind (a desk
//      hidden behind its chair is still a desk): static (a candidate for the meta-room);
//   4. move rate (moves / (sightings - 1)) at least dynamic_move_rate, with at least two steps,
//      or of a dynamic kind (a person): dynamic (moves nearly every time, or by itself);
//   5. otherwise semi_dynamic (present often, moves occasionally).
// A move is a step between consecutive sightings beyond move_distance that leaves the object's
// footprint (neither centroid inside the other sighting's box): a partial view shifts the
// centroid, it does not move the object. The detector kind is kept on the track as `kind` in
// every case; its prior decides while the history is too short (rule 1) and holds afterwards
// unless the history contradicts it (a static kind that moved, a dynamic kind that stood still
// and was always there); from_prior says when it decided.

#include "core/params.hpp"
#include "core/track.hpp"

#include <string>

namespace metaroom {

enum class TrackClass { unknown, static_object, semi_dynamic, dynamic };

/// "unknown", "static", "semi_dynamic", "dynamic" (the names gt.json and the store use).
const char* track_class_name(TrackClass c);
/// Parses those names; false for anything else.
bool parse_track_class(const std::string& name, TrackClass* out);

/// The class a detector kind suggests (case-insensitive, from the comma lists); unknown if none.
TrackClass kind_prior(const std::string& kind, const ObjectClassParams& params);

struct ClassDecision {
  TrackClass track_class = TrackClass::unknown;
  bool from_prior = false;     ///< decided by the kind prior (rule 1, or 3 / 4 by the kind)
  int rule = 0;                ///< which rule above decided [1, 5]
  int visits = 0;              ///< [count]
  int sightings = 0;           ///< [count]
  int moves = 0;               ///< steps between consecutive sightings beyond move_distance
  double presence_rate = 0.0;  ///< sightings / visits [0,1]
  double move_rate = 0.0;      ///< moves / (sightings - 1) [0,1]
};

ClassDecision classify_track(const Track& track, const ObjectClassParams& params);

}  // namespace metaroom
