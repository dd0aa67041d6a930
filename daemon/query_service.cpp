#include "daemon/query_service.hpp"

#include "proto/topics.h"

#include <algorithm>
#include <cstring>
#include <string>
#include <vector>

namespace metaroom::daemon {

namespace {
constexpr int kTakeBatch = 16;
}

QueryService::QueryService(const dds::Domain& domain, storage::Store store,
                           std::function<query::DaemonStatus()> daemon_status,
                           QueryServiceOptions options)
    : domain_(domain),
      store_(std::move(store)),
      engine_(store_, std::move(daemon_status)),
      options_(options) {
  request_topic_ = dds::create_topic(domain_, &metaroom_msgs_msg_dds__QueryRequest__desc,
                                     METAROOM_TOPIC_QUERY_REQUESTS);
  reply_topic_ = dds::create_topic(domain_, &metaroom_msgs_msg_dds__QueryReply__desc,
                                   METAROOM_TOPIC_QUERY_REPLIES);
  reader_ = dds::create_reader(domain_, request_topic_, dds::TopicKind::queries);
  writer_ = dds::create_writer(domain_, reply_topic_, dds::TopicKind::queries);
  guard_ = dds::Entity(
      dds::check(dds_create_guardcondition(domain_.participant()), "dds_create_guardcondition"));
  waitset_ =
      dds::Entity(dds::check(dds_create_waitset(domain_.participant()), "dds_create_waitset"));
  dds::check(dds_set_status_mask(reader_.get(), DDS_DATA_AVAILABLE_STATUS), "dds_set_status_mask");
  dds::check(dds_waitset_attach(waitset_.get(), reader_.get(), 0), "dds_waitset_attach");
  dds::check(dds_waitset_attach(waitset_.get(), guard_.get(), 1), "dds_waitset_attach");
}

QueryService::~QueryService() { stop(); }

void QueryService::start() {
  if (thread_.joinable()) return;
  stop_ = false;
  thread_ = std::thread([this] { run(); });
}

void QueryService::stop() {
  if (!thread_.joinable()) return;
  stop_ = true;
  dds_set_guardcondition(guard_.get(), true);
  thread_.join();
  dds_set_guardcondition(guard_.get(), false);
}

void QueryService::run() {
  while (!stop_) {
    dds_attach_t triggered[2];
    dds_waitset_wait(waitset_.get(), triggered, 2, DDS_SECS(1));
    if (stop_) break;
    for (;;) {
      void* samples[kTakeBatch] = {};
      dds_sample_info_t infos[kTakeBatch];
      const dds_return_t n = dds_take(reader_.get(), samples, infos, kTakeBatch, kTakeBatch);
      if (n <= 0) break;
      for (int i = 0; i < n; ++i) {
        if (!infos[i].valid_data) continue;
        const auto* rq = static_cast<const metaroom_msgs_msg_dds__QueryRequest_*>(samples[i]);
        answer(rq->client_id ? rq->client_id : "", rq->request_id, rq->kind ? rq->kind : "",
               rq->params_json ? rq->params_json : "");
      }
      dds_return_loan(reader_.get(), samples, n);
      if (stop_) break;
    }
  }
}

void QueryService::answer(const char* client_id, std::uint64_t request_id, const char* kind,
                          const char* params_json) {
  query::QueryResult r;
  if (client_id[0] == '\0') {
    r.status = query::Status::bad_request;
    r.error = "request has an empty client_id";
  } else {
    r = engine_.run(kind, std::string(params_json));
  }
  std::string results = r.results.is_null() ? std::string() : r.results.dump();
  if (results.size() > options_.max_results_bytes) {
    r.status = query::Status::bad_request;
    r.error = "result of " + std::to_string(results.size()) + " bytes exceeds the limit of " +
              std::to_string(options_.max_results_bytes) + " bytes: ask for a smaller page (limit)";
    r.payload.clear();
    results.clear();
  }
  const std::size_t chunk = std::max<std::size_t>(1, options_.chunk_bytes);
  const std::size_t count = r.payload.empty() ? 1 : (r.payload.size() + chunk - 1) / chunk;
  for (std::size_t i = 0; i < count; ++i) {
    metaroom_msgs_msg_dds__QueryReply_ rep{};
    rep.client_id = const_cast<char*>(client_id);
    rep.request_id = request_id;
    rep.status = static_cast<std::uint8_t>(r.status);
    rep.error = const_cast<char*>(r.error.c_str());
    // The JSON rides on the first chunk only; later chunks carry payload bytes.
    rep.results_json = const_cast<char*>(i == 0 ? results.c_str() : "");
    rep.chunk_index = static_cast<std::uint32_t>(i);
    rep.chunk_count = static_cast<std::uint32_t>(count);
    if (!r.payload.empty()) {
      const std::size_t off = i * chunk, len = std::min(chunk, r.payload.size() - off);
      rep.payload._buffer = r.payload.data() + off;
      rep.payload._length = static_cast<std::uint32_t>(len);
      rep.payload._maximum = static_cast<std::uint32_t>(len);
      rep.payload._release = false;
    }
    dds_write(writer_.get(), &rep);  // reliable keep-all: blocks under back-pressure
  }
  ++served_;
}

}  // namespace metaroom::daemon
