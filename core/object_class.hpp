#pragma once
// An object's class from its track's history (the semi-dynamic paper's three classes, learned
// instead of looked up). The rule, in order (docs/objects.md):
//   1. fewer than min_visits observations of its room: the prior of its detector kind when the
//      kind is in one of the kind lists, otherwise unknown;
//   2. presence rate (sightings / visits) below dynamic_presence: dynamic (comes and goes);
//   3. never moved (no step between sightings beyond move_distance) and presence rate at least
//      static_presence: static (a candidate for the meta-room);
//   4. move rate (moves / (sightings - 1)) at least dynamic_move_rate, with at least two steps:
//      dynamic (moves nearly every time);
//   5. otherwise semi_dynamic (present often, moves occasionally).
// The detector kind is kept on the track as `kind` in every case; it decides only while the
// history is too short.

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
  bool from_prior = false;     ///< decided by the kind prior (rule 1)
  int rule = 0;                ///< which rule above decided [1, 5]
  int visits = 0;              ///< [count]
  int sightings = 0;           ///< [count]
  int moves = 0;               ///< steps between consecutive sightings beyond move_distance
  double presence_rate = 0.0;  ///< sightings / visits [0,1]
  double move_rate = 0.0;      ///< moves / (sightings - 1) [0,1]
};

ClassDecision classify_track(const Track& track, const ObjectClassParams& params);

}  // namespace metaroom
