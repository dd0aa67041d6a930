#include "daemon/events.hpp"

#include <nlohmann/json.hpp>

#include <stdexcept>

namespace metaroom::daemon {
namespace {

using nlohmann::json;

storage::OutboxEvent make(const char* topic, const json& j, std::int64_t now_ns) {
  storage::OutboxEvent e;
  e.topic = topic;
  const std::string s = j.dump();
  e.payload.assign(s.begin(), s.end());
  e.created_ns = now_ns;
  return e;
}

json parse(const storage::OutboxEvent& e, const char* topic) {
  if (e.topic != topic)
    throw std::runtime_error("outbox event " + std::to_string(e.id) + " is a " + e.topic +
                             ", not a " + topic);
  try {
    return json::parse(e.payload.begin(), e.payload.end());
  } catch (const json::exception& x) {
    throw std::runtime_error("outbox event " + std::to_string(e.id) + " (" + topic +
                             "): malformed payload: " + x.what());
  }
}

template <class T>
T get(const json& j, const char* key, const storage::OutboxEvent& e) {
  try {
    return j.at(key).get<T>();
  } catch (const json::exception& x) {
    throw std::runtime_error("outbox event " + std::to_string(e.id) + " (" + e.topic + "): " + key +
                             ": " + x.what());
  }
}

}  // namespace

storage::OutboxEvent to_outbox(const ObservationProcessedEvent& e, std::int64_t now_ns) {
  json j = {{"robot", e.robot},
            {"room", e.room},
            {"sweep_id", e.sweep_id},
            {"observation_id", e.observation_id},
            {"metaroom_version", e.metaroom_version},
            {"previous_version", e.previous_version},
            {"points_added", e.points_added},
            {"points_removed", e.points_removed},
            {"metaroom_points", e.metaroom_points},
            {"object_count", e.object_count},
            {"seconds_observation", e.seconds_observation},
            {"seconds_update", e.seconds_update},
            {"seconds_total", e.seconds_total},
            {"stamp_ns", e.stamp_ns}};
  return make(kTopicObservationProcessed, j, now_ns);
}

storage::OutboxEvent to_outbox(const DynamicObjectEvent& e, std::int64_t now_ns) {
  json j = {{"object_id", e.object_id},
            {"track_id", e.track_id},
            {"room", e.room},
            {"observation_id", e.observation_id},
            {"class_name", e.class_name},
            {"centroid", e.centroid},
            {"box_center", e.box_center},
            {"box_extent", e.box_extent},
            {"box_yaw", e.box_yaw},
            {"points", e.points},
            {"class_score", e.class_score},
            {"pickup_score", e.pickup_score},
            {"stamp_ns", e.stamp_ns}};
  return make(kTopicDynamicObject, j, now_ns);
}

storage::OutboxEvent to_outbox(const AnomalyEvent& e, std::int64_t now_ns) {
  json j = {
      {"anomaly_id", e.anomaly_id}, {"room", e.room},        {"observation_id", e.observation_id},
      {"object_id", e.object_id},   {"kind", e.kind},        {"description", e.description},
      {"score", e.score},           {"stamp_ns", e.stamp_ns}};
  return make(kTopicAnomaly, j, now_ns);
}

ObservationProcessedEvent observation_event(const storage::OutboxEvent& o) {
  const json j = parse(o, kTopicObservationProcessed);
  ObservationProcessedEvent e;
  e.robot = get<std::string>(j, "robot", o);
  e.room = get<std::string>(j, "room", o);
  e.sweep_id = get<std::string>(j, "sweep_id", o);
  e.observation_id = get<std::int64_t>(j, "observation_id", o);
  e.metaroom_version = get<std::int64_t>(j, "metaroom_version", o);
  e.previous_version = get<std::int64_t>(j, "previous_version", o);
  e.points_added = get<std::uint64_t>(j, "points_added", o);
  e.points_removed = get<std::uint64_t>(j, "points_removed", o);
  e.metaroom_points = get<std::uint64_t>(j, "metaroom_points", o);
  e.object_count = get<std::uint32_t>(j, "object_count", o);
  e.seconds_observation = get<double>(j, "seconds_observation", o);
  e.seconds_update = get<double>(j, "seconds_update", o);
  e.seconds_total = get<double>(j, "seconds_total", o);
  e.stamp_ns = get<std::int64_t>(j, "stamp_ns", o);
  return e;
}

DynamicObjectEvent object_event(const storage::OutboxEvent& o) {
  const json j = parse(o, kTopicDynamicObject);
  DynamicObjectEvent e;
  e.object_id = get<std::int64_t>(j, "object_id", o);
  e.track_id = get<std::int64_t>(j, "track_id", o);
  e.room = get<std::string>(j, "room", o);
  e.observation_id = get<std::int64_t>(j, "observation_id", o);
  e.class_name = get<std::string>(j, "class_name", o);
  e.centroid = get<std::array<double, 3>>(j, "centroid", o);
  e.box_center = get<std::array<double, 3>>(j, "box_center", o);
  e.box_extent = get<std::array<double, 3>>(j, "box_extent", o);
  e.box_yaw = get<double>(j, "box_yaw", o);
  e.points = get<std::uint32_t>(j, "points", o);
  e.class_score = get<double>(j, "class_score", o);
  e.pickup_score = get<double>(j, "pickup_score", o);
  e.stamp_ns = get<std::int64_t>(j, "stamp_ns", o);
  return e;
}

AnomalyEvent anomaly_event(const storage::OutboxEvent& o) {
  const json j = parse(o, kTopicAnomaly);
  AnomalyEvent e;
  e.anomaly_id = get<std::int64_t>(j, "anomaly_id", o);
  e.room = get<std::string>(j, "room", o);
  e.observation_id = get<std::int64_t>(j, "observation_id", o);
  e.object_id = get<std::int64_t>(j, "object_id", o);
  e.kind = get<std::string>(j, "kind", o);
  e.description = get<std::string>(j, "description", o);
  e.score = get<double>(j, "score", o);
  e.stamp_ns = get<std::int64_t>(j, "stamp_ns", o);
  return e;
}

}  // namespace metaroom::daemon
