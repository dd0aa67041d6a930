// metaroomctl: asks metaroomd (over DDS, the default) or a database (--db FILE, read-only) about
// rooms, meta-room histories, observations, objects, tracks, trajectories, changes and
// anomalies; exports clouds; renders pictures. docs/cli.md is the manual.
//
// Exit codes (also in docs/cli.md):
//   0  success
//   1  internal error (a bug or a corrupt store: the message says which)
//   2  publish: some sweeps were rejected, failed, or never acked (the summary says how many)
//   64 usage error (bad arguments; CLI11 prints the help hint)
//   65 bad request (the daemon or the engine refused the parameters)
//   66 not found (unknown room, version, observation, object or track; missing --db file)
//   69 unavailable (no daemon answered on the DDS domain within --timeout)
//   73 cannot write the output file

#include "client/backend.hpp"
#include "client/cloud_file.hpp"
#include "client/query_client.hpp"
#include "client/render.hpp"
#include "client/table.hpp"
#include "client/time_arg.hpp"
#include "daemon/dds_publish_dirs.hpp"
#include "storage/cloud_codec.hpp"
#include "storage/store.hpp"

#include <CLI/CLI.hpp>

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <iostream>
#include <limits>
#include <memory>
#include <optional>
#include <string>

namespace {

using metaroom::client::Backend;
using metaroom::client::Column;
using metaroom::query::Status;
using nlohmann::json;

constexpr int kOk = 0, kInternal = 1, kPartial = 2, kUsage = 64, kBadRequest = 65, kNotFound = 66,
              kUnavailable = 69, kCantCreate = 73;

/// A failure with its exit code; main prints the message.
struct Failure {
  int code;
  std::string message;
};

struct Globals {
  std::string db;
  int domain = 0;
  std::string dds_config;
  double timeout_s = 5.0;
  bool json_out = false;
};

int code_of(Status s) {
  switch (s) {
    case Status::ok:
      return kOk;
    case Status::bad_request:
      return kBadRequest;
    case Status::not_found:
      return kNotFound;
    case Status::internal:
      return kInternal;
  }
  return kInternal;
}

class Session {
 public:
  explicit Session(const Globals& g) : g_(g) {}

  Backend& backend() {
    if (!backend_) {
      try {
        if (!g_.db.empty()) {
          if (access(g_.db.c_str(), F_OK) != 0)
            throw Failure{kNotFound, "database \"" + g_.db + "\" does not exist"};
          backend_ = metaroom::client::open_db_backend(g_.db);
        } else {
          backend_ = metaroom::client::open_dds_backend(
              g_.domain, g_.dds_config,
              std::chrono::milliseconds(static_cast<long>(g_.timeout_s * 1000)));
        }
      } catch (const metaroom::client::BackendUnavailable& e) {
        throw Failure{kUnavailable, e.what()};
      } catch (const metaroom::storage::StoreError& e) {
        throw Failure{kNotFound, std::string("cannot read the database: ") + e.what()};
      } catch (const metaroom::storage::SqliteError& e) {
        throw Failure{kInternal, std::string("cannot read the database: ") + e.what()};
      }
    }
    return *backend_;
  }

  /// Runs a query; a non-ok status becomes a Failure with the engine's text.
  metaroom::query::QueryResult ask(const std::string& kind, const json& params) {
    metaroom::query::QueryResult r;
    try {
      r = backend().query(kind, params);
    } catch (const metaroom::client::BackendUnavailable& e) {
      throw Failure{kUnavailable, e.what()};
    }
    if (r.status != Status::ok) throw Failure{code_of(r.status), r.error};
    return r;
  }

  bool json_out() const { return g_.json_out; }
  const Globals& globals() const { return g_; }

 private:
  const Globals& g_;
  std::unique_ptr<Backend> backend_;
};

std::int64_t parse_time(const std::string& text, const char* option) {
  if (text.empty()) return 0;
  const auto t = metaroom::client::parse_time_arg(text, metaroom::client::now_ns());
  if (!t.stamp_ns) throw Failure{kUsage, std::string(option) + ": " + t.error};
  return *t.stamp_ns;
}

void print_json(const json& j) { std::cout << j.dump(2) << '\n'; }

void print_list(Session& s, const json& results, const char* key, const std::vector<Column>& cols) {
  if (s.json_out()) return print_json(results);
  metaroom::client::print_table(std::cout, cols, results.at(key));
  for (const char* next : {"next_after_id", "next_after_version", "next_since_ns"})
    if (results.contains(next) && !results.at(next).is_null())
      std::cout << "(more: " << next << " = " << results.at(next).dump() << ")\n";
}

metaroom::PointCloud decode_payload(const metaroom::query::QueryResult& r) {
  if (r.payload.empty()) throw Failure{kInternal, "the reply carried no cloud"};
  try {
    return metaroom::storage::decode_cloud(r.payload);
  } catch (const metaroom::storage::CodecError& e) {
    throw Failure{kInternal, std::string("the reply's cloud is corrupt: ") + e.what()};
  }
}

void check_out_ext(const std::string& path, std::initializer_list<const char*> exts) {
  for (const char* e : exts) {
    const std::string ext(e);
    if (path.size() >= ext.size() && path.compare(path.size() - ext.size(), ext.size(), ext) == 0)
      return;
  }
  std::string list;
  for (const char* e : exts) list += (list.empty() ? "" : " or ") + std::string(e);
  throw Failure{kUsage, "output \"" + path + "\" must end in " + list};
}

/// A progress bar on stderr for long work (render's per-track trajectory queries, publish's
/// sweeps), drawn only when stderr is a terminal: "\r<what> [i/n] ####....\x1b[K", cleared
/// (a newline) by done(). On a pipe or file it prints nothing, so scripts and --json see no
/// control characters.
class Progress {
 public:
  Progress(std::string what, std::size_t total)
      : what_(std::move(what)), total_(total), tty_(isatty(STDERR_FILENO) != 0) {}
  ~Progress() { done(); }
  bool on_tty() const { return tty_; }
  void step(const std::string& line = "") {
    ++count_;
    if (!tty_) return;
    constexpr std::size_t kWidth = 20;
    const std::size_t filled = total_ == 0 ? kWidth : std::min(kWidth, count_ * kWidth / total_);
    std::cerr << '\r' << what_ << " [" << count_ << '/' << total_ << "] "
              << std::string(filled, '#') << std::string(kWidth - filled, '.')
              << (line.empty() ? "" : " " + line) << "\x1b[K" << std::flush;
    drawn_ = true;
  }
  void done() {
    if (drawn_) std::cerr << '\n';
    drawn_ = false;
  }

 private:
  std::string what_;
  std::size_t total_, count_ = 0;
  bool tty_, drawn_ = false;
};

metaroom::storage::OrientedBox box_of(const json& j) {
  metaroom::storage::OrientedBox b;
  const auto& c = j.at("center");
  const auto& q = j.at("rotation_wxyz");
  const auto& e = j.at("extents");
  b.center = {c[0].get<double>(), c[1].get<double>(), c[2].get<double>()};
  b.rotation = Eigen::Quaterniond(q[0].get<double>(), q[1].get<double>(), q[2].get<double>(),
                                  q[3].get<double>());
  b.extents = {e[0].get<double>(), e[1].get<double>(), e[2].get<double>()};
  return b;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "metaroomctl: ask metaroomd (over DDS) or a metaroom database (--db) about rooms, "
      "meta-rooms, objects and tracks.\nExit codes: 0 ok, 1 internal error, 64 usage, 65 bad "
      "request, 66 not found, 69 daemon unavailable, 73 cannot write output, 2 publish "
      "incomplete."};
  app.require_subcommand(1);
  Globals g;
  app.add_option("--db", g.db,
                 "read this database directly (read-only) instead of asking the daemon");
  app.add_option("--domain", g.domain, "DDS domain id of the daemon")->check(CLI::Range(0, 232));
  app.add_option("--dds-config", g.dds_config,
                 "Cyclone DDS XML (default: the embedded loopback config)");
  app.add_option("--timeout", g.timeout_s, "seconds to wait for the daemon")
      ->check(CLI::PositiveNumber);
  app.add_flag("--json", g.json_out, "print JSON instead of tables");

  // Arguments of every subcommand (one parse per process, so one set of variables is enough).
  std::string room, since, until, cls, kind, out, at, label_text;
  std::int64_t id = 0, track = 0, observation = 0, from = 0, to = 0, after_id = 0;
  int version = 0;
  constexpr int kNoLimit = std::numeric_limits<int>::min();
  int limit = kNoLimit;  // sentinel: --limit 0 must reach the engine (and be refused)

  auto add_limit = [&](CLI::App* c) {
    c->add_option("--limit", limit, "rows per page (1..10000, default 100)");
  };
  CLI::App* status = app.add_subcommand("status", "store sizes and (over DDS) the daemon's state");
  CLI::App* rooms = app.add_subcommand("rooms", "list rooms with their latest meta-room version");
  CLI::App* history = app.add_subcommand("history", "a room's meta-room versions");
  history->add_option("room", room, "room (waypoint id)")->required();
  add_limit(history);
  history->add_option("--after-version", version, "only versions after this one (paging)");
  CLI::App* observations = app.add_subcommand("observations", "a room's observations");
  observations->add_option("room", room, "room (waypoint id)")->required();
  observations->add_option("--since", since, "from this time (ISO 8601, 2h, yesterday ...)");
  observations->add_option("--until", until, "before this time");
  add_limit(observations);
  CLI::App* objects = app.add_subcommand("objects", "dynamic objects found in a room");
  objects->add_option("room", room, "room (waypoint id)")->required();
  objects->add_option("--class", cls, "static, semi_dynamic, dynamic or unknown");
  objects->add_option("--kind", kind, "detector class name, e.g. chair");
  objects->add_option("--since", since, "from this time");
  objects->add_option("--until", until, "before this time");
  objects->add_option("--track", track, "only objects of this track");
  objects->add_option("--observation", observation, "only objects of this observation");
  objects->add_option("--after-id", after_id, "only ids after this one (paging)");
  add_limit(objects);
  CLI::App* tracks =
      app.add_subcommand("tracks", "tracks (objects re-identified over time) of a room");
  tracks->add_option("room", room, "room (waypoint id)")->required();
  add_limit(tracks);
  tracks->add_option("--after-id", after_id, "only ids after this one (paging)");
  CLI::App* trajectory = app.add_subcommand("trajectory", "where a track's object was, over time");
  trajectory->add_option("track", track, "track id")->required();
  CLI::App* changes = app.add_subcommand(
      "changes", "moved, new and gone objects between two observations of a room");
  changes->add_option("room", room, "room (waypoint id)")->required();
  changes->add_option("--from", from, "earlier observation id (default: the one before --to)");
  changes->add_option("--to", to, "later observation id (default: the latest)");
  CLI::App* anomalies = app.add_subcommand("anomalies", "anomalies, newest last");
  anomalies->add_option("--room", room, "only this room");
  anomalies->add_option("--since", since, "from this time");
  anomalies->add_option("--until", until, "before this time");
  add_limit(anomalies);

  CLI::App* exp = app.add_subcommand("export", "write a cloud as .pcd or .ply");
  exp->require_subcommand(1);
  CLI::App* exp_metaroom =
      exp->add_subcommand("metaroom", "a room's meta-room (latest by default)");
  exp_metaroom->add_option("room", room, "room (waypoint id)")->required();
  exp_metaroom->add_option("file", out, "output .pcd or .ply")->required();
  auto* opt_version = exp_metaroom->add_option("--version", version, "this version");
  exp_metaroom->add_option("--at", at, "the version in force at this time")->excludes(opt_version);
  CLI::App* exp_observation =
      exp->add_subcommand("observation", "an observation's registered cloud");
  exp_observation->add_option("id", id, "observation id")->required();
  exp_observation->add_option("file", out, "output .pcd or .ply")->required();
  CLI::App* exp_object = exp->add_subcommand("object", "a dynamic object's points");
  exp_object->add_option("id", id, "object id")->required();
  exp_object->add_option("file", out, "output .pcd or .ply")->required();

  CLI::App* label = app.add_subcommand(
      "label", "label an object for the pick-up classifier (the daemon, or --db, writes it)");
  label->add_option("object", id, "object id")->required();
  label->add_option("label", label_text, "pickup or leave")
      ->required()
      ->check(CLI::IsMember({"pickup", "leave"}));

  CLI::App* publish =
      app.add_subcommand("publish", "send recorded sweep directories to the daemon");
  std::vector<std::string> sweep_dirs;
  std::string robot;
  double pace = 0.0;
  bool wait_processed = false;
  publish->add_option("sweep_dirs", sweep_dirs, "sweep directories (the simulator's format)")
      ->required()
      ->check(CLI::ExistingDirectory);
  publish->add_option("--robot", robot, "robot name (default: the one in each sweep.json)");
  publish->add_option("--pace", pace, "seconds between sweeps")->check(CLI::NonNegativeNumber);
  publish->add_flag("--wait-processed", wait_processed, "also wait until each sweep is processed");

  CLI::App* render = app.add_subcommand(
      "render", "top-down PNG of a meta-room with an observation's objects and the room's tracks");
  render->add_option("room", room, "room (waypoint id)")->required();
  render->add_option("file", out, "output .png")->required();
  render->add_option("--version", version, "meta-room version (default: the latest)");
  render->add_option("--observation", observation,
                     "objects of this observation (default: the observation of the version)");
  CLI::App* plot = app.add_subcommand("plot", "plots");
  plot->require_subcommand(1);
  CLI::App* plot_conv = plot->add_subcommand(
      "convergence", "points added and removed per meta-room version (the paper's Fig. 10)");
  plot_conv->add_option("room", room, "room (waypoint id)")->required();
  plot_conv->add_option("file", out, "output .png or .svg")->required();

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? kOk : kUsage;
  }

  Session s(g);
  try {
    if (status->parsed()) {
      const auto r = s.ask("status", json::object());
      if (s.json_out())
        print_json(r.results);
      else
        metaroom::client::print_fields(std::cout, r.results);
    } else if (rooms->parsed()) {
      print_list(s, s.ask("rooms", json::object()).results, "rooms",
                 {{"ROOM", "waypoint"},
                  {"NAME", "name"},
                  {"VERSIONS", "versions"},
                  {"POINTS", "points"},
                  {"CONVERGED", "converged"},
                  {"UPDATED", "updated"}});
    } else if (history->parsed()) {
      json p = {{"room", room}};
      if (limit != kNoLimit) p["limit"] = limit;
      if (version) p["after_version"] = version;
      print_list(s, s.ask("history", p).results, "versions",
                 {{"VERSION", "version"},
                  {"CREATED", "created"},
                  {"OBSERVATION", "observation_id"},
                  {"ADDED", "points_added"},
                  {"REMOVED", "points_removed"},
                  {"POINTS", "points"},
                  {"CONVERGED", "converged"}});
    } else if (observations->parsed()) {
      json p = {{"room", room}};
      if (!since.empty()) p["since_ns"] = parse_time(since, "--since");
      if (!until.empty()) p["until_ns"] = parse_time(until, "--until");
      if (limit != kNoLimit) p["limit"] = limit;
      print_list(s, s.ask("observations", p).results, "observations",
                 {{"ID", "id"},
                  {"STAMP", "stamp"},
                  {"STATUS", "status"},
                  {"POINTS", "points"},
                  {"CONVERGED", "/registration/converged"},
                  {"FITNESS", "/registration/fitness"},
                  {"REASON", "reason"}});
    } else if (objects->parsed()) {
      json p = {{"room", room}};
      if (!cls.empty()) p["class"] = cls;
      if (!kind.empty()) p["kind"] = kind;
      if (!since.empty()) p["since_ns"] = parse_time(since, "--since");
      if (!until.empty()) p["until_ns"] = parse_time(until, "--until");
      if (track) p["track"] = track;
      if (observation) p["observation"] = observation;
      if (after_id) p["after_id"] = after_id;
      if (limit != kNoLimit) p["limit"] = limit;
      print_list(s, s.ask("objects", p).results, "objects",
                 {{"ID", "id"},
                  {"STAMP", "stamp"},
                  {"OBS", "observation_id"},
                  {"TRACK", "track_id"},
                  {"CLASS", "class"},
                  {"KIND", "kind"},
                  {"CENTROID", "centroid"},
                  {"POINTS", "points"},
                  {"PICKUP", "pickup_probability"}});
    } else if (tracks->parsed()) {
      json p = {{"room", room}};
      if (limit != kNoLimit) p["limit"] = limit;
      if (after_id) p["after_id"] = after_id;
      print_list(s, s.ask("tracks", p).results, "tracks",
                 {{"ID", "id"},
                  {"CLASS", "class"},
                  {"KIND", "kind"},
                  {"STATE", "state"},
                  {"SEEN", "times_seen"},
                  {"MOVED", "times_moved"},
                  {"FIRST", "first_seen"},
                  {"LAST", "last_seen"}});
    } else if (trajectory->parsed()) {
      const auto r = s.ask("trajectory", {{"track", track}});
      if (s.json_out()) {
        print_json(r.results);
      } else {
        const auto& t = r.results.at("track");
        std::cout << "track " << t.at("id") << " (" << metaroom::client::cell(t.at("class")) << ", "
                  << metaroom::client::cell(t.at("kind")) << ") in "
                  << metaroom::client::cell(t.at("room")) << "\n";
        metaroom::client::print_table(std::cout,
                                      {{"STAMP", "stamp"},
                                       {"OBJECT", "object_id"},
                                       {"ROOM", "room"},
                                       {"CENTROID", "centroid"}},
                                      r.results.at("points"));
      }
    } else if (changes->parsed()) {
      json p = {{"room", room}};
      if (from) p["from"] = from;
      if (to) p["to"] = to;
      const auto r = s.ask("changes", p);
      if (s.json_out()) {
        print_json(r.results);
      } else {
        std::cout << "room " << room << ": observation " << r.results["from"]["id"] << " ("
                  << r.results["from"]["stamp"].get<std::string>() << ") -> "
                  << r.results["to"]["id"] << " (" << r.results["to"]["stamp"].get<std::string>()
                  << ")\n";
        for (const char* part : {"moved", "new", "gone", "unchanged"}) {
          std::cout << "\n" << part << " (" << r.results[part].size() << "):\n";
          std::vector<Column> cols = {{"ID", "id"},
                                      {"TRACK", "track_id"},
                                      {"CLASS", "class"},
                                      {"KIND", "kind"},
                                      {"CENTROID", "centroid"}};
          const std::string name(part);
          if (name == "moved" || name == "unchanged") cols.push_back({"DISTANCE", "distance"});
          if (name == "moved" || name == "new") {
            // Where the robot should stand to look at it (x, y in the map, heading, path).
            cols.push_back({"GOAL", "/goal/position"});
            cols.push_back({"YAW", "/goal/yaw"});
            cols.push_back({"PATH", "/goal/path_length"});
          }
          metaroom::client::print_table(std::cout, cols, r.results[part]);
          if (name == "moved" || name == "new")
            for (const auto& o : r.results[part])
              if (o.contains("goal") && !o.at("goal").at("found").get<bool>())
                std::cout << "  no goal for " << o.at("id") << ": "
                          << o.at("goal").at("failure").get<std::string>() << '\n';
        }
        if (r.results.contains("navigation")) {
          const auto& nav = r.results.at("navigation");
          std::cout << "\ngoals planned from the robot at "
                    << metaroom::client::cell(nav.at("robot")) << " (floor z "
                    << metaroom::client::cell(nav.at("floor_z")) << ", meta-room v"
                    << metaroom::client::cell(nav.at("metaroom_version")) << ", standoff "
                    << metaroom::client::cell(nav.at("standoff")) << " m)\n";
        }
      }
    } else if (anomalies->parsed()) {
      json p = json::object();
      if (!room.empty()) p["room"] = room;
      if (!since.empty()) p["since_ns"] = parse_time(since, "--since");
      if (!until.empty()) p["until_ns"] = parse_time(until, "--until");
      if (limit != kNoLimit) p["limit"] = limit;
      print_list(s, s.ask("anomalies", p).results, "anomalies",
                 {{"ID", "id"},
                  {"STAMP", "stamp"},
                  {"ROOM", "room"},
                  {"KIND", "kind"},
                  {"OBJECT", "object_id"},
                  {"TRACK", "track_id"},
                  {"SCORE", "score"},
                  {"DESCRIPTION", "description"}});
    } else if (exp->parsed()) {
      if (!metaroom::client::is_cloud_file_name(out))
        throw Failure{kUsage, "output \"" + out + "\" must end in .pcd or .ply"};
      metaroom::query::QueryResult r;
      if (exp_metaroom->parsed()) {
        json p = {{"room", room}};
        if (version) p["version"] = version;
        if (!at.empty()) p["at_ns"] = parse_time(at, "--at");
        r = s.ask("metaroom", p);
      } else if (exp_observation->parsed()) {
        r = s.ask("observation", {{"id", id}, {"cloud", true}});
      } else {
        r = s.ask("object", {{"id", id}, {"cloud", true}});
      }
      const auto cloud = decode_payload(r);
      try {
        metaroom::client::write_cloud_file(out, cloud);
      } catch (const std::runtime_error& e) {
        throw Failure{kCantCreate, e.what()};
      }
      json done = r.results;
      done["file"] = out;
      done["points_written"] = cloud.size();
      if (s.json_out())
        print_json(done);
      else
        std::cout << "wrote " << cloud.size() << " points to " << out << '\n';
    } else if (label->parsed()) {
      // The one write: over DDS the daemon stores it; with --db, a writable connection here.
      const json p = {{"object", id}, {"label", label_text}};
      metaroom::query::QueryResult r;
      if (g.db.empty()) {
        r = s.ask("label", p);
      } else {
        if (access(g.db.c_str(), F_OK) != 0)
          throw Failure{kNotFound, "database \"" + g.db + "\" does not exist"};
        std::optional<metaroom::storage::Store> store;
        try {
          store.emplace(metaroom::storage::Store::open(g.db));
        } catch (const std::exception& e) {
          throw Failure{kInternal,
                        std::string("cannot open the database for writing: ") + e.what()};
        }
        r = metaroom::query::add_label(*store, p, "metaroomctl", metaroom::client::now_ns());
        if (r.status != Status::ok) throw Failure{code_of(r.status), r.error};
      }
      if (s.json_out())
        print_json(r.results);
      else
        std::cout << "object " << id << " labelled " << label_text << " (label "
                  << r.results.at("label_id") << ")\n";
    } else if (publish->parsed()) {
      // The robot's side of the sweep protocol (daemon/dds_publish_dirs.hpp, the daemon
      // engineer's): frames out, acks back, resends when no ack came.
      // Sweeps go to the daemon, which alone writes observations: a database file cannot take
      // them, so --db is refused rather than silently ignored.
      if (!g.db.empty())
        throw Failure{kUsage, "publish sends sweeps to metaroomd over DDS; --db does not apply"};
      metaroom::dds::PublishDirsOptions o;
      o.domain_id = g.domain;
      o.config_file = g.dds_config;
      o.robot = robot;
      o.pace = pace;
      o.discovery_timeout = g.timeout_s;
      o.publish.wait_processed = wait_processed;
      Progress bar("publish", sweep_dirs.size());
      o.progress = [&](const std::string& line) {
        bar.step(line);
        if (!bar.on_tty() && !s.json_out()) std::cerr << line << '\n';
      };
      std::vector<std::filesystem::path> dirs(sweep_dirs.begin(), sweep_dirs.end());
      metaroom::dds::PublishDirsResult res;
      try {
        res = metaroom::dds::publish_sweep_dirs(dirs, o);
      } catch (const std::runtime_error& e) {
        bar.done();
        const std::string what = e.what();
        throw Failure{what.find("daemon") != std::string::npos ? kUnavailable : kNotFound, what};
      }
      bar.done();
      const json j = {{"sent", res.sent},         {"stored", res.stored},
                      {"rejected", res.rejected}, {"processed", res.processed},
                      {"failed", res.failed},     {"unacked", res.unacked},
                      {"seconds", res.seconds},   {"max_stored_latency_s", res.max_stored_latency}};
      if (s.json_out())
        print_json(j);
      else
        metaroom::client::print_fields(std::cout, j);
      if (res.rejected + res.failed + res.unacked > 0) return kPartial;
    } else if (render->parsed()) {
      check_out_ext(out, {".png"});
      json p = {{"room", room}};
      if (version) p["version"] = version;
      const auto mr = s.ask("metaroom", p);
      metaroom::client::RenderInput in;
      in.metaroom = decode_payload(mr);
      const int v = mr.results["version"]["version"].get<int>();
      if (observation == 0)
        observation = mr.results["version"]["observation_id"].get<std::int64_t>();
      in.title = room + "  meta-room v" + std::to_string(v) +
                 (observation ? "  objects of observation " + std::to_string(observation) : "");
      if (observation) {
        const auto objs = s.ask("objects", {{"observation", observation}, {"limit", 10000}});
        for (const auto& o : objs.results["objects"])
          in.objects.push_back(
              {o["id"].get<std::int64_t>(), o["class"].get<std::string>(), box_of(o["box"])});
      }
      json tp = {{"room", room}, {"limit", 10000}};
      // Keep the reply alive: a range-for over a temporary's member would dangle.
      const auto track_list = s.ask("tracks", tp);
      // One trajectory query per track: over DDS with hundreds of tracks, seconds of work.
      Progress bar("render: trajectories", track_list.results["tracks"].size());
      for (const auto& t : track_list.results["tracks"]) {
        bar.step();
        const auto tr = s.ask("trajectory", {{"track", t["id"]}});
        metaroom::client::RenderTrack rt;
        rt.id = t["id"].get<std::int64_t>();
        for (const auto& pt : tr.results["points"])
          if (pt["room"] == room)
            rt.points.emplace_back(pt["centroid"][0].get<double>(), pt["centroid"][1].get<double>(),
                                   pt["centroid"][2].get<double>());
        if (rt.points.size() >= 2) in.tracks.push_back(std::move(rt));
      }
      bar.done();
      metaroom::client::RenderInfo info;
      try {
        info = metaroom::client::render_topdown(in, out);
      } catch (const std::runtime_error& e) {
        throw Failure{kCantCreate, e.what()};
      }
      const json done = {{"file", out},
                         {"width", info.width},
                         {"height", info.height},
                         {"resolution", info.resolution},
                         {"x_min", info.x_min},
                         {"y_max", info.y_max},
                         {"map_left", info.map_left},
                         {"map_top", info.map_top},
                         {"version", v},
                         {"observation_id", observation},
                         {"objects", in.objects.size()},
                         {"tracks", in.tracks.size()}};
      if (s.json_out())
        print_json(done);
      else
        std::cout << "wrote " << out << " (" << info.width << " x " << info.height << " px, "
                  << info.resolution * 100 << " cm/px, " << in.objects.size() << " objects, "
                  << in.tracks.size() << " tracks)\n";
    } else if (plot_conv->parsed()) {
      check_out_ext(out, {".png", ".svg"});
      std::vector<metaroom::client::ConvergencePoint> pts;
      json p = {{"room", room}, {"limit", 10000}};
      for (;;) {
        const auto h = s.ask("history", p);
        for (const auto& v : h.results["versions"])
          pts.push_back({v["version"].get<int>(), v["points_added"].get<int>(),
                         v["points_removed"].get<int>()});
        if (h.results["next_after_version"].is_null()) break;
        p["after_version"] = h.results["next_after_version"];
      }
      if (pts.empty()) throw Failure{kNotFound, "room \"" + room + "\" has no meta-room versions"};
      try {
        metaroom::client::plot_convergence(room + ": points added / removed per version", pts, out);
      } catch (const std::runtime_error& e) {
        throw Failure{kCantCreate, e.what()};
      }
      if (s.json_out())
        print_json({{"file", out}, {"versions", pts.size()}});
      else
        std::cout << "wrote " << out << " (" << pts.size() << " versions)\n";
    }
  } catch (const Failure& f) {
    std::cerr << "metaroomctl: " << f.message << '\n';
    return f.code;
  } catch (const std::exception& e) {
    std::cerr << "metaroomctl: internal error: " << e.what() << '\n';
    return kInternal;
  }
  return kOk;
}
