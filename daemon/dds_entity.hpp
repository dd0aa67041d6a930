#pragma once
// Small RAII wrappers around the Cyclone DDS C API (dds/dds.h): an owned entity handle, a domain
// with its participant created from an XML config, topics, readers and writers, and the QoS of
// each metaroom topic. DDS stays in daemon/ (and the tools that link metaroom_dds): never in
// core/ or storage/.
//
// Threading: Cyclone DDS entities may be used from several threads at once (the C API is
// thread-safe); each wrapper object itself must not be moved while another thread uses it.

#include <dds/dds.h>

#include <stdexcept>
#include <string>
#include <utility>

namespace metaroom::dds {

/// A DDS call failed: `code()` is the dds_return_t, what() names the call and dds_strretcode.
class DdsError : public std::runtime_error {
 public:
  DdsError(dds_return_t code, const std::string& what);
  dds_return_t code() const { return code_; }

 private:
  dds_return_t code_;
};

/// Throws DdsError when `rc` < 0; returns it otherwise.
dds_return_t check(dds_return_t rc, const char* what);

/// Owns a DDS entity; deletes it (and its children) on destruction.
class Entity {
 public:
  Entity() = default;
  explicit Entity(dds_entity_t handle) : handle_(handle) {}
  ~Entity() { reset(); }
  Entity(Entity&& o) noexcept : handle_(std::exchange(o.handle_, 0)) {}
  Entity& operator=(Entity&& o) noexcept {
    if (this != &o) {
      reset();
      handle_ = std::exchange(o.handle_, 0);
    }
    return *this;
  }
  Entity(const Entity&) = delete;
  Entity& operator=(const Entity&) = delete;
  dds_entity_t get() const { return handle_; }
  explicit operator bool() const { return handle_ > 0; }
  void reset();

 private:
  dds_entity_t handle_ = 0;
};

/// Owns a dds_qos_t.
class Qos {
 public:
  Qos() : qos_(dds_create_qos()) {}
  ~Qos() { dds_delete_qos(qos_); }
  Qos(const Qos&) = delete;
  Qos& operator=(const Qos&) = delete;
  dds_qos_t* get() const { return qos_; }

 private:
  dds_qos_t* qos_;
};

/// The loopback Cyclone DDS config shipped as config/cyclonedds.xml, embedded at build time.
const char* embedded_loopback_config();

/// A DDS domain (created from `config_xml`, or the embedded loopback config when empty) and one
/// participant on it. Deleting it deletes every topic, reader and writer created under it.
class Domain {
 public:
  Domain(dds_domainid_t domain_id, const std::string& config_xml);
  ~Domain();
  Domain(const Domain&) = delete;
  Domain& operator=(const Domain&) = delete;
  dds_entity_t participant() const { return participant_.get(); }
  dds_domainid_t id() const { return id_; }

 private:
  dds_domainid_t id_;
  Entity domain_;
  Entity participant_;
};

/// Reads the Cyclone XML file `path` ("" -> the embedded loopback config). Throws
/// std::runtime_error naming the file when it cannot be read.
std::string load_cyclone_config(const std::string& path);

enum class TopicKind {
  sweep_frames,  ///< reliable, keep-all, bounded resource limits (back-pressure), volatile
  sweep_acks,    ///< reliable, keep-all, bounded, volatile
  events,        ///< reliable, keep-last 1000, transient-local (late joiners get recent events)
  queries,       ///< reliable, keep-all, bounded, volatile
};

/// Sets the QoS of `kind` on `qos`, for a reader or a writer (resource limits differ).
void set_qos(dds_qos_t* qos, TopicKind kind, bool writer);

dds_entity_t create_topic(const Domain& d, const dds_topic_descriptor_t* desc, const char* name);
Entity create_reader(const Domain& d, dds_entity_t topic, TopicKind kind);
Entity create_writer(const Domain& d, dds_entity_t topic, TopicKind kind);

/// Waits up to `timeout` for `writer` to match at least `count` readers. True when matched.
bool wait_for_readers(dds_entity_t writer, int count, dds_duration_t timeout);

/// Frames a writer may hold unacknowledged before dds_write blocks (keep-all back-pressure).
inline constexpr int kSweepFrameQueueDepth = 64;

}  // namespace metaroom::dds
