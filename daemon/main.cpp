// metaroomd: the meta-room daemon. Today it loads and validates its configuration and logs
// every resolved value; the DDS service and batch mode are built on this entry point.

#include "daemon/config.hpp"
#include "daemon/logging.hpp"

#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include <exception>
#include <iostream>

namespace {

constexpr int kExitConfig =
    78;  // EX_CONFIG (sysexits.h): systemd shows it as "configuration error"

void log_config(const metaroom::daemon::DaemonConfig& config, const std::string& source) {
  spdlog::info("config: {}", source);
  for (const auto& [key, value] : metaroom::daemon::describe(config))
    spdlog::info("  {} = {}", key, value);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"metaroomd: long-term meta-rooms of changing indoor spaces"};
  std::string config_path;
  std::string log_level;
  bool check_config = false;
  app.add_option("-c,--config", config_path, "TOML config file (default: the built-in defaults)")
      ->check(CLI::ExistingFile);
  app.add_option("--log-level", log_level,
                 "trace, debug, info, warn, error, critical, off (overrides [log] level)");
  app.add_flag("--check-config", check_config,
               "validate the config, print every resolved value, exit");
  CLI11_PARSE(app, argc, argv);

  try {
    metaroom::daemon::setup_logging(log_level.empty() ? "info" : log_level);
    metaroom::daemon::DaemonConfig config;
    try {
      config = config_path.empty() ? metaroom::daemon::DaemonConfig{}
                                   : metaroom::daemon::load_config(config_path);
    } catch (const metaroom::daemon::ConfigError& e) {
      spdlog::error("config error: {}", e.what());
      return kExitConfig;
    }
    if (log_level.empty()) metaroom::daemon::set_log_level(config.log.level);
    log_config(config, config_path.empty() ? "<built-in defaults>" : config_path);
    if (check_config) {
      spdlog::info("config OK");
      return 0;
    }
    spdlog::error("the DDS service is not part of this build yet; use --check-config");
    return 2;
  } catch (const std::exception& e) {
    spdlog::critical("fatal: {}", e.what());
    return 1;
  }
}
