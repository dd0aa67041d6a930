#include "core/object_class.hpp"

#include <algorithm>
#include <cctype>
#include <sstream>

namespace metaroom {

const char* object_class_name(ObjectClass c) {
  switch (c) {
    case ObjectClass::static_object:
      return "static";
    case ObjectClass::semi_dynamic:
      return "semi_dynamic";
    case ObjectClass::dynamic:
      return "dynamic";
    case ObjectClass::unknown:
      break;
  }
  return "unknown";
}

bool parse_object_class(const std::string& name, ObjectClass* out) {
  for (ObjectClass c : {ObjectClass::unknown, ObjectClass::static_object, ObjectClass::semi_dynamic,
                        ObjectClass::dynamic}) {
    if (name == object_class_name(c)) {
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

ObjectClass kind_prior(const std::string& kind, const ObjectClassParams& params) {
  const std::string k = lower_trimmed(kind);
  if (k.empty()) return ObjectClass::unknown;
  if (in_list(k, params.dynamic_kinds)) return ObjectClass::dynamic;
  if (in_list(k, params.semi_dynamic_kinds)) return ObjectClass::semi_dynamic;
  if (in_list(k, params.static_kinds)) return ObjectClass::static_object;
  return ObjectClass::unknown;
}

ClassDecision classify_track(const Track& track, const ObjectClassParams& params) {
  ClassDecision d;
  d.visits = std::max(track.visits, track.sightings());
  d.sightings = track.sightings();
  for (std::size_t i = 1; i < track.trajectory.size(); ++i) {
    const double step =
        (track.trajectory[i].centroid - track.trajectory[i - 1].centroid).head<2>().norm();
    if (step > params.move_distance) ++d.moves;
  }
  d.presence_rate = d.visits > 0 ? static_cast<double>(d.sightings) / d.visits : 0.0;
  d.move_rate = d.sightings > 1 ? static_cast<double>(d.moves) / (d.sightings - 1) : 0.0;
  if (d.visits < params.min_visits) {
    d.rule = 1;
    d.object_class = kind_prior(track.kind, params);
    d.from_prior = d.object_class != ObjectClass::unknown;
    return d;
  }
  if (d.presence_rate < params.dynamic_presence) {
    d.rule = 2;
    d.object_class = ObjectClass::dynamic;
  } else if (d.moves == 0 && d.presence_rate >= params.static_presence) {
    d.rule = 3;
    d.object_class = ObjectClass::static_object;
  } else if (d.sightings >= 3 && d.move_rate >= params.dynamic_move_rate) {
    d.rule = 4;
    d.object_class = ObjectClass::dynamic;
  } else {
    d.rule = 5;
    d.object_class = ObjectClass::semi_dynamic;
  }
  return d;
}

}  // namespace metaroom
