#pragma once
// Publishes outbox events on their DDS topics (rt/metaroom/observations, dynamic_objects,
// anomalies) and marks them published in the store. ObservationProcessed payloads are completed
// from the store (observation id, version, points added/removed) because those ids only exist
// after the commit that wrote the event (events.hpp).
//
// Threading: publish() may be called from several threads, each with its own Store (DDS writes
// are thread-safe); the same event may then be published twice, which consumers tolerate
// (event_id).

#include "daemon/dds_entity.hpp"
#include "daemon/events.hpp"
#include "storage/store.hpp"

#include <vector>

namespace metaroom::daemon {

class EventPublisher {
 public:
  explicit EventPublisher(const dds::Domain& domain);

  /// Publishes `events` and marks those written as published. Returns how many were written.
  /// A malformed payload is logged, marked published (it can never succeed) and skipped.
  std::size_t publish(storage::Store& store, const std::vector<storage::OutboxEvent>& events);

  /// Publishes every pending outbox event (start-up after a crash).
  std::size_t publish_pending(storage::Store& store);

  /// Completes an ObservationProcessed event from the store.
  static ObservationProcessedEvent resolve(storage::Store& store, ObservationProcessedEvent e);

 private:
  dds::Entity observations_, objects_, anomalies_;
};

}  // namespace metaroom::daemon
