#pragma once
// Events the daemon publishes (ObservationProcessed, DynamicObject, Anomaly). The pipeline writes
// them into the store's outbox inside the observation's transaction, as JSON payloads; the
// publisher (dds_events.hpp) turns each outbox row into its DDS sample, with the outbox row id
// as event_id, and marks it published. After a crash between publishing and marking, an event is
// published again with the same event_id: delivery is at least once, consumers drop ids seen.
//
// Threading: free functions without shared state.

#include "storage/records.hpp"

#include <array>
#include <cstdint>
#include <string>

namespace metaroom::daemon {

inline constexpr const char* kTopicObservationProcessed = "ObservationProcessed";
inline constexpr const char* kTopicDynamicObject = "DynamicObject";
inline constexpr const char* kTopicAnomaly = "Anomaly";

struct ObservationProcessedEvent {
  std::string robot, room, sweep_id;
  std::int64_t observation_id = 0;
  std::int64_t metaroom_version = 0;
  std::int64_t previous_version = 0;
  std::uint64_t points_added = 0, points_removed = 0, metaroom_points = 0;
  std::uint32_t object_count = 0;
  double seconds_observation = 0, seconds_update = 0, seconds_total = 0;
  std::int64_t stamp_ns = 0;
};

struct DynamicObjectEvent {
  std::int64_t object_id = 0, track_id = 0;
  std::string room;
  std::int64_t observation_id = 0;
  std::string class_name;
  std::array<double, 3> centroid{}, box_center{}, box_extent{};
  double box_yaw = 0;
  std::uint32_t points = 0;
  double class_score = 0, pickup_score = 0;
  std::int64_t stamp_ns = 0;
};

struct AnomalyEvent {
  std::int64_t anomaly_id = 0;
  std::string room;
  std::int64_t observation_id = 0, object_id = 0;
  std::string kind, description;
  double score = 0;
  std::int64_t stamp_ns = 0;
};

storage::OutboxEvent to_outbox(const ObservationProcessedEvent& e, std::int64_t now_ns);
storage::OutboxEvent to_outbox(const DynamicObjectEvent& e, std::int64_t now_ns);
storage::OutboxEvent to_outbox(const AnomalyEvent& e, std::int64_t now_ns);

/// Parse an outbox payload. Throw std::runtime_error naming the topic for a malformed payload.
ObservationProcessedEvent observation_event(const storage::OutboxEvent& e);
DynamicObjectEvent object_event(const storage::OutboxEvent& e);
AnomalyEvent anomaly_event(const storage::OutboxEvent& e);

}  // namespace metaroom::daemon
