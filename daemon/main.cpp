// metaroomd: the meta-room daemon.
//   metaroomd [--config FILE]                      the DDS service (service.hpp)
//   metaroomd --check-config [--config FILE]       validate, print every resolved value, exit
//   metaroomd ingest --db FILE [--room R] PATH...  batch ingest (batch.hpp)
//   metaroomd rebuild --db FILE [--room R]         batch re-processing
// main catches, logs and returns non-zero: 78 (EX_CONFIG) for config errors, 64 (EX_USAGE) for
// bad arguments, 1 for failures, 2 when a batch had inputs that failed.

#include "daemon/batch.hpp"
#include "daemon/config.hpp"
#include "daemon/logging.hpp"
#include "daemon/service.hpp"

#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include <exception>
#include <iostream>

namespace {

constexpr int kExitConfig =
    78;                         // EX_CONFIG (sysexits.h): systemd shows it as "configuration error"
constexpr int kExitUsage = 64;  // EX_USAGE

void log_config(const metaroom::daemon::DaemonConfig& config, const std::string& source) {
  spdlog::info("config: {}", source);
  for (const auto& [key, value] : metaroom::daemon::describe(config))
    spdlog::info("  {} = {}", key, value);
}

int report(const char* what, const metaroom::daemon::BatchResult& r) {
  spdlog::info("{}: {} stored, {} already stored, {} processed, {} failed", what, r.stored,
               r.already_stored, r.processed, r.failed);
  return r.failed > 0 ? 2 : 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"metaroomd: long-term meta-rooms of changing indoor spaces"};
  std::string config_path;
  std::string log_level;
  bool check_config = false;
  std::vector<std::string> overrides;
  app.add_option("-c,--config", config_path, "TOML config file (default: the built-in defaults)")
      ->check(CLI::ExistingFile);
  app.add_option("--log-level", log_level,
                 "trace, debug, info, warn, error, critical, off (overrides [log] level)");
  app.add_option("--set", overrides,
                 "section.key=value over the config file (repeatable; kept on SIGHUP reload)");
  app.add_flag("--check-config", check_config,
               "validate the config, print every resolved value, exit");

  std::string db, room;
  std::vector<std::string> paths;
  CLI::App* ingest = app.add_subcommand(
      "ingest", "store and process sweep directories or PCD/PLY clouds (no DDS)");
  ingest->add_option("--db", db, "SQLite store (created when missing)")->required();
  ingest->add_option("--room", room, "room of every input (required for PCD/PLY)");
  ingest->add_option("paths", paths, "sweep directories, .pcd or .ply files")->required();
  CLI::App* rebuild =
      app.add_subcommand("rebuild", "re-process the stored raw sweeps into new meta-room versions");
  rebuild->add_option("--db", db, "SQLite store")->required()->check(CLI::ExistingFile);
  rebuild->add_option("--room", room, "only this room");
  app.require_subcommand(0, 1);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? 0 : kExitUsage;
  }

  try {
    metaroom::daemon::setup_logging(log_level.empty() ? "info" : log_level);
    metaroom::daemon::DaemonConfig config;
    try {
      config = config_path.empty() ? metaroom::daemon::DaemonConfig{}
                                   : metaroom::daemon::load_config(config_path);
      if (!overrides.empty())
        config = metaroom::daemon::apply_overrides(std::move(config), overrides, "--set");
    } catch (const metaroom::daemon::ConfigError& e) {
      spdlog::error("config error: {}", e.what());
      return kExitConfig;
    }
    if (log_level.empty()) metaroom::daemon::set_log_level(config.log.level);
    std::string source = config_path.empty() ? "<built-in defaults>" : config_path;
    for (const std::string& o : overrides) source += " --set " + o;
    log_config(config, source);
    if (check_config) {
      spdlog::info("config OK");
      return 0;
    }
    if (ingest->parsed())
      return report("ingest", metaroom::daemon::batch_ingest(config, db, room, paths));
    if (rebuild->parsed())
      return report("rebuild", metaroom::daemon::batch_rebuild(config, db, room));
    return metaroom::daemon::run_service(config, config_path, overrides);
  } catch (const std::exception& e) {
    spdlog::critical("fatal: {}", e.what());
    return 1;
  }
}
