#include "daemon/dds_entity.hpp"

#include <chrono>
#include <fstream>
#include <sstream>
#include <thread>

namespace metaroom::dds {

DdsError::DdsError(dds_return_t code, const std::string& what)
    : std::runtime_error(what + ": " + dds_strretcode(code)), code_(code) {}

dds_return_t check(dds_return_t rc, const char* what) {
  if (rc < 0) throw DdsError(rc, what);
  return rc;
}

void Entity::reset() {
  if (handle_ > 0) dds_delete(handle_);
  handle_ = 0;
}

Domain::Domain(dds_domainid_t domain_id, const std::string& config_xml) : id_(domain_id) {
  const std::string& xml =
      config_xml.empty() ? std::string(embedded_loopback_config()) : config_xml;
  const dds_entity_t d = dds_create_domain(domain_id, xml.c_str());
  // A second Domain object for the same id in one process shares the first one's domain.
  if (d < 0 && d != DDS_RETCODE_PRECONDITION_NOT_MET) check(d, "dds_create_domain");
  if (d > 0) domain_ = Entity(d);
  participant_ =
      Entity(check(dds_create_participant(domain_id, nullptr, nullptr), "dds_create_participant"));
}

Domain::~Domain() {
  participant_.reset();
  domain_.reset();
}

std::string load_cyclone_config(const std::string& path) {
  if (path.empty()) return embedded_loopback_config();
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot read the Cyclone DDS config " + path);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

void set_qos(dds_qos_t* qos, TopicKind kind, bool writer) {
  // max_blocking_time: how long dds_write waits for room in a full keep-all history
  // (back-pressure) before failing with DDS_RETCODE_TIMEOUT.
  dds_qset_reliability(qos, DDS_RELIABILITY_RELIABLE, DDS_SECS(10));
  switch (kind) {
    case TopicKind::sweep_frames:
      dds_qset_history(qos, DDS_HISTORY_KEEP_ALL, 0);
      dds_qset_durability(qos, DDS_DURABILITY_VOLATILE);
      // A 640x480 depth+RGB frame is 1.5 MB: 64 frames bound the reader at ~100 MB. When the
      // daemon falls behind, the reader fills, the writer's history fills and dds_write blocks.
      dds_qset_resource_limits(qos, kSweepFrameQueueDepth, DDS_LENGTH_UNLIMITED,
                               DDS_LENGTH_UNLIMITED);
      break;
    case TopicKind::sweep_acks:
    case TopicKind::queries:
      dds_qset_history(qos, DDS_HISTORY_KEEP_ALL, 0);
      dds_qset_durability(qos, DDS_DURABILITY_VOLATILE);
      dds_qset_resource_limits(qos, 4096, DDS_LENGTH_UNLIMITED, DDS_LENGTH_UNLIMITED);
      break;
    case TopicKind::events:
      dds_qset_history(qos, DDS_HISTORY_KEEP_LAST, 1000);
      dds_qset_durability(qos, DDS_DURABILITY_TRANSIENT_LOCAL);
      if (writer)
        dds_qset_durability_service(qos, 0, DDS_HISTORY_KEEP_LAST, 1000, DDS_LENGTH_UNLIMITED,
                                    DDS_LENGTH_UNLIMITED, DDS_LENGTH_UNLIMITED);
      break;
  }
}

dds_entity_t create_topic(const Domain& d, const dds_topic_descriptor_t* desc, const char* name) {
  // Topics are owned by the participant (deleted with it); one per type and name.
  return check(dds_create_topic(d.participant(), desc, name, nullptr, nullptr), "dds_create_topic");
}

Entity create_reader(const Domain& d, dds_entity_t topic, TopicKind kind) {
  Qos qos;
  set_qos(qos.get(), kind, false);
  return Entity(
      check(dds_create_reader(d.participant(), topic, qos.get(), nullptr), "dds_create_reader"));
}

Entity create_writer(const Domain& d, dds_entity_t topic, TopicKind kind) {
  Qos qos;
  set_qos(qos.get(), kind, true);
  return Entity(
      check(dds_create_writer(d.participant(), topic, qos.get(), nullptr), "dds_create_writer"));
}

bool wait_for_readers(dds_entity_t writer, int count, dds_duration_t timeout) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::nanoseconds(timeout);
  for (;;) {
    dds_publication_matched_status_t st{};
    check(dds_get_publication_matched_status(writer, &st), "dds_get_publication_matched_status");
    if (st.current_count >= static_cast<std::uint32_t>(count)) return true;
    if (std::chrono::steady_clock::now() >= deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
}

}  // namespace metaroom::dds
