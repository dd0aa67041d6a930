#include "daemon/query_service.hpp"

#include "client/query_wire.hpp"
#include "proto/topics.h"

#include <pthread.h>
#include <sched.h>
#include <sys/resource.h>
#include <time.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <future>
#include <stdexcept>
#include <string>
#include <vector>

namespace metaroom::daemon {

namespace {

constexpr int kTakeBatch = 16;
constexpr std::size_t kMaxTimes = 65536;

double thread_cpu_ms() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) * 1e3 + static_cast<double>(ts.tv_nsec) / 1e6;
}

void map_store(storage::Store& store, std::int64_t bytes) {
  if (bytes > 0) store.database().exec("PRAGMA mmap_size=" + std::to_string(bytes));
}

// SCHED_FIFO for the calling thread; "" when applied (or not asked for), else why not.
std::string apply_realtime_priority(int priority) {
  if (priority == 0) return "";
  sched_param sp{};
  sp.sched_priority = priority;
  const int err = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp);
  if (err == 0) return "";
  return "query service: SCHED_FIFO priority " + std::to_string(priority) + " refused (" +
         std::strerror(err) +
         "; needs CAP_SYS_NICE or RLIMIT_RTPRIO >= the priority, systemd LimitRTPRIO=): answering "
         "at normal priority";
}

// The participant of the writer `publication` matched by `reader`; false when it is no longer
// matched (its participant has left).
bool writer_participant(dds_entity_t reader, dds_instance_handle_t publication, dds_guid_t& out) {
  dds_builtintopic_endpoint_t* ep = dds_get_matched_publication_data(reader, publication);
  if (ep == nullptr) return false;
  out = ep->participant_key;
  dds_builtintopic_free_endpoint(ep);
  return true;
}

}  // namespace

QueryService::QueryService(const dds::Domain& domain, storage::Store store,
                           std::function<query::DaemonStatus()> daemon_status,
                           QueryServiceOptions options,
                           std::shared_ptr<const query::ReadModel> read_model)
    : domain_(domain),
      options_(options),
      store_(std::move(store)),
      read_model_(std::move(read_model)),
      engine_(store_, daemon_status, options.navigation) {
  map_store(store_, options_.mmap_bytes);
  engine_.use_read_model(read_model_.get());
  if (options_.slow_lane) {
    slow_store_.emplace(
        storage::Store::open_read_only(store_.database().path(), store_.options().busy_timeout_ms));
    map_store(*slow_store_, options_.mmap_bytes);
    slow_engine_ =
        std::make_unique<query::QueryEngine>(*slow_store_, daemon_status, options.navigation);
    slow_engine_->use_read_model(read_model_.get());
  }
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
  if (options_.answer_in_listener) {
    // A reply writer that never blocks the receive thread (see answer_in_listener).
    dds::Qos qos;
    dds::set_qos(qos.get(), dds::TopicKind::queries, true);
    dds_qset_reliability(qos.get(), DDS_RELIABILITY_RELIABLE, 0);
    listener_writer_ = dds::Entity(
        dds::check(dds_create_writer(domain_.participant(), reply_topic_, qos.get(), nullptr),
                   "dds_create_writer(listener replies)"));
  }
}

void QueryService::on_requests(dds_entity_t, void* arg) {
  auto* self = static_cast<QueryService*>(arg);
  ++self->in_listener_;
  if (!self->stop_) self->take_requests(true);
  --self->in_listener_;
}

QueryService::~QueryService() { stop(); }

void QueryService::start() {
  if (thread_.joinable()) return;
  if (options_.realtime_priority < 0 || options_.realtime_priority > 99)
    throw std::invalid_argument("query service: realtime_priority " +
                                std::to_string(options_.realtime_priority) +
                                " is outside [0, 99] (0: normal scheduling)");
  stop_ = false;
  std::promise<std::string> priority;
  std::future<std::string> applied = priority.get_future();
  thread_ = std::thread([this, &priority] {
    priority.set_value(apply_realtime_priority(options_.realtime_priority));
    run();
  });
  priority_warning_ = applied.get();
  if (slow_engine_) slow_thread_ = std::thread([this] { run_slow(); });
  if (options_.answer_in_listener) {
    dds_listener_t* l = dds_create_listener(this);
    dds_lset_data_available(l, &QueryService::on_requests);
    const dds_return_t rc = dds_set_listener(reader_.get(), l);
    dds_delete_listener(l);
    dds::check(rc, "dds_set_listener(query requests)");
    take_requests(true);  // requests that arrived before the listener was set
  }
}

void QueryService::stop() {
  if (!thread_.joinable()) return;
  stop_ = true;
  if (options_.answer_in_listener) {
    dds_set_listener(reader_.get(), nullptr);
    while (in_listener_ > 0) std::this_thread::sleep_for(std::chrono::microseconds(100));
    std::lock_guard<std::mutex> lock(slow_mutex_);
    handed_over_.clear();
  }
  handed_cv_.notify_all();
  dds_set_guardcondition(guard_.get(), true);
  thread_.join();
  dds_set_guardcondition(guard_.get(), false);
  if (slow_thread_.joinable()) {
    {
      std::lock_guard<std::mutex> lock(slow_mutex_);
      slow_queue_.clear();
    }
    slow_cv_.notify_all();
    slow_thread_.join();
  }
}

bool QueryService::is_slow(const std::string& kind, const std::string& params_json) {
  // label: a write may wait for the ingest's commit (busy_timeout).
  if (kind == "metaroom" || kind == "changes" || kind == "status" || kind == "label") return true;
  if (kind != "observation" && kind != "object") return false;
  // Rows alone are quick; their clouds are not.
  const nlohmann::json p = nlohmann::json::parse(params_json, nullptr, false);
  return p.is_object() && p.contains("cloud") && p.at("cloud") == true;
}

void QueryService::run() {
  if (options_.answer_in_listener) return run_handed_over();
  while (!stop_) {
    dds_attach_t triggered[2];
    // Held requests are polled every millisecond (discovery gives this waitset no event).
    dds_waitset_wait(waitset_.get(), triggered, 2, held_.empty() ? DDS_SECS(1) : DDS_MSECS(1));
    if (stop_) break;
    take_requests(false);
    release_held(held_);
  }
}

void QueryService::release_held(std::deque<Request>& waiting) {
  for (auto it = waiting.begin(); it != waiting.end() && !stop_;) {
    // The slow lane writes on writer_ as this thread does.
    if (!reply_can_go(writer_.get(), *it)) {
      ++it;
      continue;
    }
    Request rq = std::move(*it);
    it = waiting.erase(it);
    if (slow_engine_ && is_slow(rq.kind, rq.params_json)) {
      {
        std::lock_guard<std::mutex> lock(slow_mutex_);
        slow_queue_.push_back(std::move(rq));
      }
      slow_cv_.notify_one();
    } else {
      dispatch(std::move(rq));
    }
  }
}

void QueryService::run_handed_over() {
  // Requests whose reply reader was not matched yet, oldest first; polled every millisecond
  // (discovery gives no event this thread could wait on without a listener of its own).
  std::deque<Request> waiting;
  for (;;) {
    std::deque<Request> batch;
    {
      std::unique_lock<std::mutex> lock(slow_mutex_);
      const auto ready = [this] { return stop_.load() || !handed_over_.empty(); };
      if (waiting.empty())
        handed_cv_.wait(lock, ready);
      else
        handed_cv_.wait_for(lock, std::chrono::milliseconds(1), ready);
      if (stop_) return;
      batch.swap(handed_over_);
    }
    for (Request& rq : batch) waiting.push_back(std::move(rq));
    release_held(waiting);
  }
}

void QueryService::dispatch(Request rq) {
  std::lock_guard<std::mutex> lock(engine_mutex_);
  answer(engine_, rq, writer_.get());
}

bool QueryService::participant_of(dds_entity_t entity, dds_instance_handle_t handle,
                                  bool subscription, dds_guid_t& out) const {
  {
    std::lock_guard<std::mutex> lock(participants_mutex_);
    const auto it = participants_.find(handle);
    if (it != participants_.end()) {
      out = it->second;
      return true;
    }
  }
  dds_builtintopic_endpoint_t* ep = subscription ? dds_get_matched_subscription_data(entity, handle)
                                                 : dds_get_matched_publication_data(entity, handle);
  if (ep == nullptr) return false;
  out = ep->participant_key;
  dds_builtintopic_free_endpoint(ep);
  std::lock_guard<std::mutex> lock(participants_mutex_);
  if (participants_.size() >= 4096) participants_.clear();  // bounded: clients come and go
  participants_.emplace(handle, out);
  return true;
}

bool QueryService::reply_reader_matched(dds_entity_t writer, const Request& rq) const {
  if (!rq.has_participant) return true;  // nothing to wait for
  // Every matched reader is looked through, however many clients there are: the array grows
  // to the count the call reports (readers may match between two calls: asked again).
  std::vector<dds_instance_handle_t> handles(64);
  dds_return_t n = 0;
  for (;;) {
    n = dds_get_matched_subscriptions(writer, handles.data(), handles.size());
    if (n < 0) return true;  // an error: written, as without the hold
    if (static_cast<std::size_t>(n) <= handles.size()) break;
    handles.resize(static_cast<std::size_t>(n) + 16);
  }
  for (dds_return_t i = 0; i < n; ++i) {
    dds_guid_t p{};
    if (participant_of(writer, handles[i], true, p) &&
        std::memcmp(&p, &rq.participant, sizeof p) == 0)
      return true;
  }
  return false;
}

bool QueryService::reply_can_go(dds_entity_t writer, Request& rq) const {
  const double waited =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - rq.taken)
          .count();
  if (rq.held) rq.match_wait_ms = waited;
  if (reply_reader_matched(writer, rq)) return true;
  dds_guid_t still{};
  const bool gone = !writer_participant(reader_.get(), rq.publication, still);
  // Gone or waited long enough: written anyway, as before (lost if the reader never comes).
  return gone || waited >= options_.reply_match_wait_ms;
}

void QueryService::take_requests(bool in_listener) {
  {
    for (;;) {
      void* samples[kTakeBatch] = {};
      dds_sample_info_t infos[kTakeBatch];
      const dds_return_t n = dds_take(reader_.get(), samples, infos, kTakeBatch, kTakeBatch);
      if (n <= 0) break;
      std::vector<Request> requests;
      const auto taken = std::chrono::steady_clock::now();
      for (int i = 0; i < n; ++i) {
        if (!infos[i].valid_data) continue;
        const auto* rq = static_cast<const metaroom_msgs_msg_dds__QueryRequest_*>(samples[i]);
        Request r{rq->client_id ? rq->client_id : "",     rq->request_id, rq->kind ? rq->kind : "",
                  rq->params_json ? rq->params_json : "", taken,          rq->reply_format};
        r.publication = infos[i].publication_handle;
        if (options_.reply_match_wait_ms > 0)
          r.has_participant = participant_of(reader_.get(), r.publication, false, r.participant);
        requests.push_back(std::move(r));
      }
      dds_return_loan(reader_.get(), samples, n);  // before answering: the loan is not held long
      for (Request& rq : requests) {
        const bool slow = is_slow(rq.kind, rq.params_json);
        const bool to_slow_lane = slow_engine_ && !rq.client_id.empty() && slow;
        // The writer this request's reply goes out on.
        const dds_entity_t writer = in_listener && !slow ? listener_writer_.get() : writer_.get();
        if (!rq.client_id.empty() && !reply_reader_matched(writer, rq)) {
          // The client's reply reader is not discovered yet: a reply now would be lost to it.
          // The service thread holds the request until it is (never this receive thread).
          ++held_for_match_;
          rq.held = true;
          if (in_listener) {
            {
              std::lock_guard<std::mutex> lock(slow_mutex_);
              handed_over_.push_back(std::move(rq));
            }
            handed_cv_.notify_one();
            if (stop_) break;
            continue;
          }
          held_.push_back(std::move(rq));  // run() answers it once it can go, others meanwhile
          if (stop_) break;
          continue;
        }
        if (to_slow_lane) {
          {
            std::lock_guard<std::mutex> lock(slow_mutex_);
            slow_queue_.push_back(std::move(rq));
          }
          slow_cv_.notify_one();
        } else if (in_listener && slow) {
          // No slow lane: clouds and the like are written in chunks, blocking, by the service
          // thread, never on the receive thread.
          {
            std::lock_guard<std::mutex> lock(slow_mutex_);
            handed_over_.push_back(std::move(rq));
          }
          handed_cv_.notify_one();
        } else if (in_listener) {
          // Never wait for the service thread here: it may hold the engine while it blocks in a
          // reliable write whose acknowledgements only this receive thread can deliver.
          bool written = false;
          {
            std::unique_lock<std::mutex> lock(engine_mutex_, std::try_to_lock);
            if (lock.owns_lock()) written = answer(engine_, rq, listener_writer_.get());
          }
          if (!written) {  // the history is full or the engine busy: the service thread writes it
            {
              std::lock_guard<std::mutex> lock(slow_mutex_);
              handed_over_.push_back(std::move(rq));
            }
            handed_cv_.notify_one();
          }
        } else {
          answer(engine_, rq, writer_.get());
        }
        if (stop_) break;
      }
      if (stop_) break;
    }
  }
}

void QueryService::run_slow() {
  for (;;) {
    Request rq;
    {
      std::unique_lock<std::mutex> lock(slow_mutex_);
      slow_cv_.wait(lock, [this] { return stop_.load() || !slow_queue_.empty(); });
      if (stop_) return;
      rq = std::move(slow_queue_.front());
      slow_queue_.pop_front();
    }
    answer(*slow_engine_, rq, writer_.get());
  }
}

query::QueryResult QueryService::label(const Request& rq) {
  query::QueryResult r;
  if (!options_.labels) {
    r.status = query::Status::bad_request;
    r.error =
        "this query service does not take labels (read-only); metaroomctl --db FILE label "
        "writes to the database directly";
    return r;
  }
  const nlohmann::json p = rq.params_json.empty()
                               ? nlohmann::json::object()
                               : nlohmann::json::parse(rq.params_json, nullptr, false);
  if (p.is_discarded()) {
    r.status = query::Status::bad_request;
    r.error = "parameters are not valid JSON";
    return r;
  }
  try {
    if (!label_store_) {
      storage::StoreOptions o;
      o.busy_timeout_ms = store_.options().busy_timeout_ms;
      label_store_.emplace(storage::Store::open(store_.database().path(), o));
    }
  } catch (const std::exception& e) {
    r.status = query::Status::internal;
    r.error = std::string("cannot open the store for writing: ") + e.what();
    return r;
  }
  const auto now = std::chrono::system_clock::now().time_since_epoch();
  // The label's source names the DDS client that gave it.
  return query::add_label(*label_store_, p, "dds:" + rq.client_id,
                          std::chrono::duration_cast<std::chrono::nanoseconds>(now).count());
}

std::vector<AnswerTime> QueryService::answer_times() const {
  std::lock_guard<std::mutex> lock(times_mutex_);
  if (times_.size() < kMaxTimes) return times_;
  std::vector<AnswerTime> out(times_.begin() + static_cast<std::ptrdiff_t>(times_next_),
                              times_.end());
  out.insert(out.end(), times_.begin(), times_.begin() + static_cast<std::ptrdiff_t>(times_next_));
  return out;
}

bool QueryService::answer(query::QueryEngine& engine, const Request& rq, dds_entity_t writer) {
  const auto t0 = std::chrono::steady_clock::now();
  const double cpu0 = thread_cpu_ms();
  rusage u0{}, u1{};
  getrusage(RUSAGE_THREAD, &u0);
  query::QueryResult r;
  if (rq.client_id.empty()) {
    r.status = query::Status::bad_request;
    r.error = "request has an empty client_id";
  } else if (rq.reply_format != query::kReplyJson && rq.reply_format != query::kReplyRows) {
    r.status = query::Status::bad_request;
    r.error = "unknown reply_format " + std::to_string(rq.reply_format) +
              " (0: JSON text, 1: typed rows for objects and trajectory)";
  } else if (rq.kind == "label") {
    r = label(rq);
  } else if (rq.reply_format == query::kReplyRows) {
    r = engine.run_rows(rq.kind, rq.params_json);  // JSON text for the kinds without rows
  } else {
    r = options_.text_rows ? engine.run_text(rq.kind, rq.params_json)
                           : engine.run(rq.kind, rq.params_json);
  }
  // run_text fills results_text; run() and label() fill the tree.
  std::string results = r.results.is_null() ? std::move(r.results_text) : r.results.dump();
  const std::size_t result_bytes = results.size() + query::wire_bytes(r.rows);
  if (result_bytes > options_.max_results_bytes) {
    r.status = query::Status::bad_request;
    r.error = "result of " + std::to_string(result_bytes) + " bytes exceeds the limit of " +
              std::to_string(options_.max_results_bytes) + " bytes: ask for a smaller page (limit)";
    r.payload.clear();
    r.rows = {};
    results.clear();
  }
  query::WireRows wire;  // points into r.rows until written
  if (r.rows.present) wire.fill(r.rows);
  const auto t_engine = std::chrono::steady_clock::now();
  const double engine_cpu = thread_cpu_ms() - cpu0;
  getrusage(RUSAGE_THREAD, &u1);
  const std::size_t chunk = std::max<std::size_t>(1, options_.chunk_bytes);
  const std::size_t count = r.payload.empty() ? 1 : (r.payload.size() + chunk - 1) / chunk;
  for (std::size_t i = 0; i < count; ++i) {
    metaroom_msgs_msg_dds__QueryReply_ rep{};
    rep.client_id = const_cast<char*>(rq.client_id.c_str());
    rep.request_id = rq.request_id;
    rep.status = static_cast<std::uint8_t>(r.status);
    rep.error = const_cast<char*>(r.error.c_str());
    // The JSON rides on the first chunk only; later chunks carry payload bytes.
    rep.results_json = const_cast<char*>(i == 0 ? results.c_str() : "");
    rep.chunk_index = static_cast<std::uint32_t>(i);
    rep.chunk_count = static_cast<std::uint32_t>(count);
    if (i == 0 && r.rows.present) wire.attach(rep);  // rows kinds have no payload: one chunk
    if (!r.payload.empty()) {
      const std::size_t off = i * chunk, len = std::min(chunk, r.payload.size() - off);
      rep.payload._buffer = r.payload.data() + off;
      rep.payload._length = static_cast<std::uint32_t>(len);
      rep.payload._maximum = static_cast<std::uint32_t>(len);
      rep.payload._release = false;
    }
    // Reliable keep-all: blocks under back-pressure, except the listener's writer, which
    // fails at once (nothing written) and the service thread writes the reply instead.
    if (dds_write(writer, &rep) == DDS_RETCODE_TIMEOUT && writer == listener_writer_.get() &&
        i == 0)
      return false;
  }
  const auto t_end = std::chrono::steady_clock::now();
  const double ms = std::chrono::duration<double, std::milli>(t_end - t0).count();
  const double engine_ms = std::chrono::duration<double, std::milli>(t_engine - t0).count();
  const auto ns = [](std::chrono::steady_clock::time_point t) {
    return std::chrono::duration_cast<std::chrono::nanoseconds>(t.time_since_epoch()).count();
  };
  const AnswerTime at{rq.kind,
                      ms,
                      engine_ms,
                      rq.request_id,
                      ns(rq.taken),
                      ns(t_end),
                      engine_cpu,
                      u1.ru_minflt - u0.ru_minflt,
                      u1.ru_nvcsw - u0.ru_nvcsw,
                      u1.ru_nivcsw - u0.ru_nivcsw,
                      rq.match_wait_ms};
  {
    std::lock_guard<std::mutex> lock(times_mutex_);
    if (times_.size() < kMaxTimes) {
      times_.push_back(at);
    } else {
      times_[times_next_] = at;
      times_next_ = (times_next_ + 1) % kMaxTimes;
    }
  }
  ++served_;
  return true;
}

}  // namespace metaroom::daemon
