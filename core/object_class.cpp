#include "core/object_class.hpp"

#include <algorithm>
#include <cctype>
#include <sstream>

namespace metaroom {

const char* track_class_name(TrackClass c) {
  switch (c) {
    case TrackClass::static_object:
      return "static";
    case TrackClass::semi_dynamic:
      return "semi_dynamic";
    case TrackClass::dynamic:
      return "dynamic";
    case TrackClass::unknown:
      break;
  }
  return "unknown";
}

bool parse_track_class(const std::string& name, TrackClass* out) {
  for (TrackClass c : {TrackClass::unknown, TrackClass::static_object, TrackClass::semi_dynamic,
                       TrackClass::dynamic}) {
    if (name == track_class_name(c)) {
      if (out) *out = c;
      return true;
    }
  }
  return false;
}

namespace {

std::string lower_trimmed(const std::string& s) {
  std::string out;
  for (char ch : s) {
    if (!std::isspace(static_cast<unsigned char>(ch)))
      out += static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  }
  return out;
}

bool in_list(const std::string& kind, const std::string& list) {
  std::istringstream in(list);
  std::string item;
  while (std::getline(in, item, ',')) {
    if (!item.empty() && lower_trimmed(item) == kind) return true;
  }
  return false;
}

}  // namespace

TrackClass kind_prior(const std::string& kind, const ObjectClassParams& params) {
  const std::string k = lower_trimmed(kind);
  if (k.empty()) return TrackClass::unknown;
  if (in_list(k, params.dynamic_kinds)) return TrackClass::dynamic;
  if (in_list(k, params.semi_dynamic_kinds)) return TrackClass::semi_dynamic;
  if (in_list(k, params.static_kinds)) return TrackClass::static_object;
  return TrackClass::unknown;
}

ClassDecision classify_track(const Track& track, const ObjectClassParams& params) {
  ClassDecision d;
  d.visits = std::max(track.visits, track.sightings());
  d.sightings = track.sightings();
  for (std::size_t i = 1; i < track.trajectory.size(); ++i) {
    const TrajectoryPoint& a = track.trajectory[i - 1];
    const TrajectoryPoint& b = track.trajectory[i];
    const double step = (b.centroid - a.centroid).head<2>().norm();
    // A partial view (a desk half hidden by the chair in front of it) shifts the centroid
    // within the object's own footprint; a move takes it out: neither centroid may lie in the
    // other sighting's box footprint (as re-identification's partial views where it stood).
    const bool within = box_footprint_contains(a.box, b.centroid.x(), b.centroid.y(), 0.0) ||
                        box_footprint_contains(b.box, a.centroid.x(), a.centroid.y(), 0.0);
    if (step > params.move_distance && !within) ++d.moves;
  }
  d.presence_rate = d.visits > 0 ? static_cast<double>(d.sightings) / d.visits : 0.0;
  d.move_rate = d.sightings > 1 ? static_cast<double>(d.moves) / (d.sightings - 1) : 0.0;
  if (d.visits < params.min_visits) {
    d.rule = 1;
    d.track_class = kind_prior(track.kind, params);
    d.from_prior = d.track_class != TrackClass::unknown;
    return d;
  }
  // The detector kind's prior holds unless the history contradicts it: a static kind (desk)
  // that never moved is static however often it was hidden; a dynamic kind (person) is dynamic
  // unless it never moved and is nearly always there (rule 3). People move by themselves, so a
  // person seated on a chair moves only when the chair does, and a track that took several
  // people (one at a time) looks present often: neither is semi-dynamic.
  const TrackClass prior = kind_prior(track.kind, params);
  if (d.presence_rate < params.dynamic_presence) {
    d.rule = 2;
    d.track_class = TrackClass::dynamic;
  } else if (d.moves == 0 &&
             (d.presence_rate >= params.static_presence || prior == TrackClass::static_object)) {
    d.rule = 3;
    d.track_class = TrackClass::static_object;
    d.from_prior = d.presence_rate < params.static_presence;
  } else if ((d.sightings >= 3 && d.move_rate >= params.dynamic_move_rate) ||
             prior == TrackClass::dynamic) {
    d.rule = 4;
    d.track_class = TrackClass::dynamic;
    d.from_prior = !(d.sightings >= 3 && d.move_rate >= params.dynamic_move_rate);
  } else {
    d.rule = 5;
    d.track_class = TrackClass::semi_dynamic;
  }
  return d;
}

}  // namespace metaroom
