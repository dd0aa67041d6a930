#include "client/query_client.hpp"

#include "client/query_wire.hpp"
#include "proto/topics.h"

#include <unistd.h>

#include <atomic>
#include <cstring>
#include <map>
#include <thread>

namespace metaroom::client {

namespace {

bool keep_reply(const void* sample, void* arg) {
  const auto* r = static_cast<const metaroom_msgs_msg_dds__QueryReply_*>(sample);
  const auto* id = static_cast<const std::string*>(arg);
  return r->client_id != nullptr && *id == r->client_id;
}

std::string make_client_id() {
  static std::atomic<int> counter{0};
  char host[64] = {};
  gethostname(host, sizeof host - 1);
  return std::string("metaroomctl-") + host + "-" + std::to_string(getpid()) + "-" +
         std::to_string(counter++);
}

}  // namespace

struct QueryClient::Impl {
  const dds::Domain& domain;
  dds_entity_t request_topic = 0, reply_topic = 0;
  dds::Entity writer, reader, waitset, readcond;
  std::uint64_t next_request = 1;
  std::string id;  // the filter's argument: must stay at this address
  explicit Impl(const dds::Domain& d) : domain(d) {}
};

QueryClient::QueryClient(const dds::Domain& domain, std::string client_id)
    : impl_(std::make_unique<Impl>(domain)),
      client_id_(client_id.empty() ? make_client_id() : std::move(client_id)) {
  impl_->id = client_id_;
  impl_->request_topic = dds::create_topic(domain, &metaroom_msgs_msg_dds__QueryRequest__desc,
                                           METAROOM_TOPIC_QUERY_REQUESTS);
  impl_->reply_topic = dds::create_topic(domain, &metaroom_msgs_msg_dds__QueryReply__desc,
                                         METAROOM_TOPIC_QUERY_REPLIES);
  dds_topic_filter filter{};
  filter.mode = DDS_TOPIC_FILTER_SAMPLE_ARG;
  filter.f.sample_arg = &keep_reply;
  filter.arg = &impl_->id;
  dds::check(dds_set_topic_filter_extended(impl_->reply_topic, &filter),
             "dds_set_topic_filter_extended");
  impl_->writer = dds::create_writer(domain, impl_->request_topic, dds::TopicKind::queries);
  impl_->reader = dds::create_reader(domain, impl_->reply_topic, dds::TopicKind::queries);
  impl_->waitset =
      dds::Entity(dds::check(dds_create_waitset(domain.participant()), "dds_create_waitset"));
  impl_->readcond = dds::Entity(dds::check(
      dds_create_readcondition(impl_->reader.get(), DDS_ANY_STATE), "dds_create_readcondition"));
  dds::check(dds_waitset_attach(impl_->waitset.get(), impl_->readcond.get(), 0),
             "dds_waitset_attach");
}

QueryClient::~QueryClient() {
  // Readers before the topic whose filter points into impl_.
  impl_->readcond.reset();
  impl_->waitset.reset();
  impl_->reader.reset();
  impl_->writer.reset();
  dds_delete(impl_->reply_topic);
  dds_delete(impl_->request_topic);
}

bool QueryClient::wait_for_service(std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  for (;;) {
    dds_publication_matched_status_t pub{};
    dds_subscription_matched_status_t sub{};
    dds_get_publication_matched_status(impl_->writer.get(), &pub);
    dds_get_subscription_matched_status(impl_->reader.get(), &sub);
    if (pub.current_count > 0 && sub.current_count > 0) return true;
    if (std::chrono::steady_clock::now() >= deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
}

query::QueryResult QueryClient::query(const std::string& kind, const nlohmann::json& params,
                                      std::chrono::milliseconds timeout) {
  return query_raw(kind, params.dump(), timeout);
}

namespace {
bool has_rows(const std::string& kind) { return kind == "objects" || kind == "trajectory"; }
}  // namespace

query::QueryResult QueryClient::query_raw(const std::string& kind, const std::string& params_json,
                                          std::chrono::milliseconds timeout) {
  query::QueryResult r = exchange(
      kind, params_json, typed_ && has_rows(kind) ? query::kReplyRows : query::kReplyJson, timeout);
  if (r.rows.present) {
    // The tree metaroomctl --db gives (the goldens): the rows back into run()'s shape.
    r.results = query::results_tree(r);
    r.rows = {};
    timing_.decoded = std::chrono::steady_clock::now();
  }
  return r;
}

query::QueryResult QueryClient::query_rows(const std::string& kind, const nlohmann::json& params,
                                           std::chrono::milliseconds timeout) {
  return exchange(kind, params.dump(), has_rows(kind) ? query::kReplyRows : query::kReplyJson,
                  timeout);
}

query::QueryResult QueryClient::exchange(const std::string& kind, const std::string& params_json,
                                         std::uint8_t reply_format,
                                         std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  if (!wait_for_service(timeout))
    throw BackendUnavailable("no metaroomd query service on DDS domain " +
                             std::to_string(impl_->domain.id()) +
                             " (is the daemon running? --db FILE reads a database directly)");
  const std::uint64_t request_id = impl_->next_request++;
  metaroom_msgs_msg_dds__QueryRequest_ rq{};
  rq.client_id = const_cast<char*>(client_id_.c_str());
  rq.request_id = request_id;
  rq.kind = const_cast<char*>(kind.c_str());
  rq.params_json = const_cast<char*>(params_json.c_str());
  rq.reply_format = reply_format;
  dds::check(dds_write(impl_->writer.get(), &rq), "dds_write(QueryRequest)");
  timing_ = {request_id, std::chrono::steady_clock::now(), {}, {}};

  query::QueryResult result;
  std::map<std::uint32_t, std::vector<std::uint8_t>> chunks;
  std::uint32_t chunk_count = 0;
  bool have_json = false;
  std::string rows_error;
  for (;;) {
    constexpr int kBatch = 16;
    void* samples[kBatch] = {};
    dds_sample_info_t infos[kBatch];
    const dds_return_t n = dds_take(impl_->reader.get(), samples, infos, kBatch, kBatch);
    for (int i = 0; i < n; ++i) {
      if (!infos[i].valid_data) continue;
      const auto* r = static_cast<const metaroom_msgs_msg_dds__QueryReply_*>(samples[i]);
      if (r->request_id != request_id) continue;  // a late reply to an abandoned request
      chunk_count = r->chunk_count;
      if (r->chunk_index == 0) {
        timing_.received = std::chrono::steady_clock::now();
        result.status = static_cast<query::Status>(r->status);
        result.error = r->error ? r->error : "";
        // Parsed in place from the sample (no copy of the text first); with typed rows it holds
        // only the result's other members (a few dozen bytes).
        const char* text = r->results_json ? r->results_json : "";
        const std::size_t len = std::strlen(text);
        result.results =
            len == 0 ? nlohmann::json() : nlohmann::json::parse(text, text + len, nullptr, false);
        have_json = true;
        if (r->format == query::kReplyRows && !result.results.is_discarded()) {
          std::string why;
          if (!query::read_wire_rows(*r, result.rows, why)) {
            result.rows = {};
            rows_error = "the reply's typed rows are malformed: " + why;
          }
        } else if (r->format != query::kReplyJson) {
          rows_error = "the reply has unknown format " + std::to_string(r->format);
        }
      }
      chunks[r->chunk_index].assign(r->payload._buffer, r->payload._buffer + r->payload._length);
    }
    if (n > 0) dds_return_loan(impl_->reader.get(), samples, n);
    if (have_json && chunks.size() >= chunk_count) break;
    const auto now = std::chrono::steady_clock::now();
    if (now >= deadline) {
      // Which side it was: the request never reached a service, or it did and the reply did
      // not come (lost, e.g. written before the service matched this reader; or not answered).
      const bool acked = dds_wait_for_acks(impl_->writer.get(), 0) == DDS_RETCODE_OK;
      throw BackendUnavailable(
          "no reply to " + kind + " request " + std::to_string(request_id) + " within " +
          std::to_string(timeout.count()) + " ms" +
          (acked ? " (the query service acknowledged the request; its reply did not arrive)"
                 : " (the query service has not acknowledged the request)"));
    }
    dds_waitset_wait(impl_->waitset.get(), nullptr, 0,
                     std::chrono::duration_cast<std::chrono::nanoseconds>(deadline - now).count());
  }
  if (result.results.is_discarded()) {
    result.status = query::Status::internal;
    result.error = "the reply's results_json is not valid JSON";
    result.results = nullptr;
  } else if (!rows_error.empty()) {
    result.status = query::Status::internal;
    result.error = rows_error;
    result.results = nullptr;
  }
  for (auto& [index, bytes] : chunks)
    result.payload.insert(result.payload.end(), bytes.begin(), bytes.end());
  timing_.decoded = std::chrono::steady_clock::now();
  return result;
}

namespace {

class DdsBackend final : public Backend {
 public:
  DdsBackend(int domain_id, const std::string& config, std::chrono::milliseconds timeout)
      : domain_(static_cast<dds_domainid_t>(domain_id), dds::load_cyclone_config(config)),
        client_(domain_),
        timeout_(timeout) {
    if (!client_.wait_for_service(timeout))
      throw BackendUnavailable("no metaroomd query service on DDS domain " +
                               std::to_string(domain_id) +
                               " (is the daemon running? --db FILE reads a database directly)");
  }
  query::QueryResult query(const std::string& kind, const nlohmann::json& params) override {
    return client_.query(kind, params, timeout_);
  }

 private:
  dds::Domain domain_;
  QueryClient client_;
  std::chrono::milliseconds timeout_;
};

}  // namespace

std::unique_ptr<Backend> open_dds_backend(int domain_id, const std::string& cyclone_config,
                                          std::chrono::milliseconds timeout) {
  return std::make_unique<DdsBackend>(domain_id, cyclone_config, timeout);
}

}  // namespace metaroom::client
