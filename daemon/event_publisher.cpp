#include "daemon/event_publisher.hpp"

#include "daemon/dds_sweep_frame.hpp"
#include "topics.h"

#include <spdlog/spdlog.h>

#include <cstring>

namespace metaroom::daemon {
namespace {

char* cstr(const std::string& s) { return const_cast<char*>(s.c_str()); }

}  // namespace

EventPublisher::EventPublisher(const dds::Domain& d) {
  using dds::TopicKind;
  observations_ =
      dds::create_writer(d,
                         dds::create_topic(d, &metaroom_msgs_msg_dds__ObservationProcessed__desc,
                                           METAROOM_TOPIC_OBSERVATIONS),
                         TopicKind::events);
  objects_ = dds::create_writer(d,
                                dds::create_topic(d, &metaroom_msgs_msg_dds__DynamicObject__desc,
                                                  METAROOM_TOPIC_DYNAMIC_OBJECTS),
                                TopicKind::events);
  anomalies_ = dds::create_writer(
      d, dds::create_topic(d, &metaroom_msgs_msg_dds__Anomaly__desc, METAROOM_TOPIC_ANOMALIES),
      TopicKind::events);
}

ObservationProcessedEvent EventPublisher::resolve(storage::Store& store,
                                                  ObservationProcessedEvent e) {
  if (e.observation_id != 0) return e;
  const auto room = store.room(e.room);
  if (!room) return e;
  storage::Id sweep_row = 0;
  if (!e.robot.empty() && !e.sweep_id.empty())
    if (auto id = store.find_sweep(e.robot, e.sweep_id)) sweep_row = *id;
  for (const auto& o : store.observations(room->id, e.stamp_ns, e.stamp_ns + 1, 100, false)) {
    if (sweep_row == 0 || o.sweep_id == sweep_row) e.observation_id = o.id;
  }
  e.metaroom_version = e.previous_version;
  for (const auto& v : store.history(room->id, static_cast<int>(e.previous_version), 16)) {
    if (v.observation_id == e.observation_id && e.observation_id != 0) {
      e.metaroom_version = v.version;
      e.points_added = static_cast<std::uint64_t>(v.points_added);
      e.points_removed = static_cast<std::uint64_t>(v.points_removed);
      e.metaroom_points = static_cast<std::uint64_t>(v.point_count);
    }
  }
  if (e.metaroom_points == 0 && e.metaroom_version > 0)
    if (auto v = store.version_info(room->id, static_cast<int>(e.metaroom_version)))
      e.metaroom_points = static_cast<std::uint64_t>(v->point_count);
  return e;
}

std::size_t EventPublisher::publish(storage::Store& store,
                                    const std::vector<storage::OutboxEvent>& events) {
  std::vector<storage::Id> done;
  for (const auto& o : events) {
    try {
      dds_return_t rc = DDS_RETCODE_OK;
      const auto event_id = static_cast<std::uint64_t>(o.id);
      if (o.topic == kTopicObservationProcessed) {
        const ObservationProcessedEvent e = resolve(store, observation_event(o));
        metaroom_msgs_msg_dds__ObservationProcessed_ s{};
        s.event_id = event_id;
        s.robot = cstr(e.robot);
        s.room = cstr(e.room);
        s.sweep_id = cstr(e.sweep_id);
        s.observation_id = e.observation_id;
        s.metaroom_version = e.metaroom_version;
        s.previous_version = e.previous_version;
        s.points_added = e.points_added;
        s.points_removed = e.points_removed;
        s.metaroom_points = e.metaroom_points;
        s.object_count = e.object_count;
        s.seconds_observation = e.seconds_observation;
        s.seconds_update = e.seconds_update;
        s.seconds_total = e.seconds_total;
        s.stamp = dds::to_time(e.stamp_ns);
        rc = dds_write(observations_.get(), &s);
      } else if (o.topic == kTopicDynamicObject) {
        const DynamicObjectEvent e = object_event(o);
        metaroom_msgs_msg_dds__DynamicObject_ s{};
        s.event_id = event_id;
        s.object_id = e.object_id;
        s.track_id = e.track_id;
        s.room = cstr(e.room);
        s.observation_id = e.observation_id;
        s.class_name = cstr(e.class_name);
        std::memcpy(s.centroid, e.centroid.data(), sizeof s.centroid);
        std::memcpy(s.box_center, e.box_center.data(), sizeof s.box_center);
        std::memcpy(s.box_extent, e.box_extent.data(), sizeof s.box_extent);
        s.box_yaw = e.box_yaw;
        s.points = e.points;
        s.class_score = e.class_score;
        s.pickup_score = e.pickup_score;
        s.stamp = dds::to_time(e.stamp_ns);
        rc = dds_write(objects_.get(), &s);
      } else if (o.topic == kTopicAnomaly) {
        const AnomalyEvent e = anomaly_event(o);
        metaroom_msgs_msg_dds__Anomaly_ s{};
        s.event_id = event_id;
        s.anomaly_id = e.anomaly_id;
        s.room = cstr(e.room);
        s.observation_id = e.observation_id;
        s.object_id = e.object_id;
        s.kind = cstr(e.kind);
        s.description = cstr(e.description);
        s.score = e.score;
        s.stamp = dds::to_time(e.stamp_ns);
        rc = dds_write(anomalies_.get(), &s);
      } else {
        spdlog::error("outbox event {}: unknown topic '{}'; dropped", o.id, o.topic);
      }
      if (rc != DDS_RETCODE_OK) {
        spdlog::warn("outbox event {} ({}): dds_write failed: {}; kept for the next try", o.id,
                     o.topic, dds_strretcode(rc));
        continue;
      }
      done.push_back(o.id);
    } catch (const std::runtime_error& e) {
      spdlog::error("{}; dropped", e.what());
      done.push_back(o.id);
    }
  }
  if (!done.empty()) store.mark_published(done, dds::now_ns());
  return done.size();
}

std::size_t EventPublisher::publish_pending(storage::Store& store) {
  std::size_t n = 0;
  for (;;) {
    const auto events = store.pending_events(500);
    if (events.empty()) break;
    const std::size_t k = publish(store, events);
    n += k;
    if (k < events.size()) break;  // some writes failed: try again later
  }
  return n;
}

}  // namespace metaroom::daemon
