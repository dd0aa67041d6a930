#pragma once
// Logging setup for metaroomd and the tools: spdlog to stderr. On a TTY with colours; under
// systemd (stderr connected to the journal) each line starts with a <N> syslog priority prefix,
// which journald turns into the entry's priority; otherwise plain text with no colour codes.

#include <string>

namespace metaroom::daemon {

/// Installs the default logger. `level` is one of trace, debug, info, warn, error, critical,
/// off; anything else throws std::invalid_argument naming it.
void setup_logging(const std::string& level, const std::string& name = "metaroomd");

/// Changes the level of the installed logger (SIGHUP reload). Throws like setup_logging.
void set_log_level(const std::string& level);

/// True when stderr is the systemd journal (JOURNAL_STREAM names stderr's device and inode).
bool stderr_is_journal();

}  // namespace metaroom::daemon
