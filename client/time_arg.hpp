#pragma once
// Time arguments of metaroomctl: ISO 8601 ("2026-12-13T07:30:00Z", "2026-12-13T09:30:00+02:00",
// "2026-12-13"), relative durations back from now ("90s", "15m", "2h", "3d", "1w"), and the
// words "now", "today" and "yesterday" (midnight UTC). Results are ns since the Unix epoch (UTC).

#include <cstdint>
#include <optional>
#include <string>

namespace metaroom::client {

struct TimeArg {
  std::optional<std::int64_t> stamp_ns;  ///< set when the text parsed
  std::string error;                     ///< why it did not, naming the text
};

/// Parses `text` relative to `now_ns` (passed in so that tests are deterministic).
TimeArg parse_time_arg(const std::string& text, std::int64_t now_ns);

/// The current time [ns since the Unix epoch, UTC].
std::int64_t now_ns();

/// ISO 8601 in UTC with milliseconds, for tables: "2026-12-13T07:30:00.000Z".
std::string format_time(std::int64_t stamp_ns);

}  // namespace metaroom::client
