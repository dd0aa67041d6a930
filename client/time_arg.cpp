#include "client/time_arg.hpp"

#include <cctype>
#include <chrono>
#include <cstdio>
#include <regex>

namespace metaroom::client {
namespace {

constexpr std::int64_t kSecond = 1000000000LL;
constexpr std::int64_t kDay = 86400LL * kSecond;

// Days since 1970-01-01 of a proleptic Gregorian date (H. Hinnant's algorithm).
std::int64_t days_from_civil(std::int64_t y, unsigned m, unsigned d) {
  y -= m <= 2;
  const std::int64_t era = (y >= 0 ? y : y - 399) / 400;
  const unsigned yoe = static_cast<unsigned>(y - era * 400);
  const unsigned doy = (153 * (m + (m > 2 ? -3 : 9)) + 2) / 5 + d - 1;
  const unsigned doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
  return era * 146097 + static_cast<std::int64_t>(doe) - 719468;
}

bool valid_date(int y, int m, int d) {
  static constexpr int kDays[] = {31, 28, 31, 30, 31, 30, 31, 31, 30, 31, 30, 31};
  if (m < 1 || m > 12 || d < 1) return false;
  const bool leap = (y % 4 == 0 && y % 100 != 0) || y % 400 == 0;
  return d <= kDays[m - 1] + ((m == 2 && leap) ? 1 : 0);
}

TimeArg fail(const std::string& text, const std::string& why) {
  return TimeArg{std::nullopt, "invalid time '" + text + "': " + why};
}

}  // namespace

TimeArg parse_time_arg(const std::string& text, std::int64_t now) {
  const std::int64_t midnight = now - ((now % kDay) + kDay) % kDay;
  if (text == "now") return {now, {}};
  if (text == "today") return {midnight, {}};
  if (text == "yesterday") return {midnight - kDay, {}};

  static const std::regex relative(R"(^(\d{1,9})\s*(s|m|h|d|w)$)");
  std::smatch m;
  if (std::regex_match(text, m, relative)) {
    const std::int64_t n = std::stoll(m[1].str());
    const char unit = m[2].str()[0];
    const std::int64_t scale = unit == 's'   ? kSecond
                               : unit == 'm' ? 60 * kSecond
                               : unit == 'h' ? 3600 * kSecond
                               : unit == 'd' ? kDay
                                             : 7 * kDay;
    return {now - n * scale, {}};
  }

  static const std::regex iso(
      R"(^(\d{4})-(\d{2})-(\d{2})(?:[T ](\d{2}):(\d{2})(?::(\d{2})(?:\.(\d{1,9}))?)?(Z|[+-]\d{2}:?\d{2})?)?$)");
  if (!std::regex_match(text, m, iso)) {
    return fail(text,
                "expected ISO 8601 (2026-12-13T07:30:00Z), a duration back from now (2h, 3d) "
                "or now/today/yesterday");
  }
  const int year = std::stoi(m[1].str()), month = std::stoi(m[2].str()),
            day = std::stoi(m[3].str());
  if (!valid_date(year, month, day)) return fail(text, "no such date");
  const int hour = m[4].matched ? std::stoi(m[4].str()) : 0;
  const int minute = m[5].matched ? std::stoi(m[5].str()) : 0;
  const int second = m[6].matched ? std::stoi(m[6].str()) : 0;
  if (hour > 23 || minute > 59 || second > 60) return fail(text, "no such time of day");
  std::int64_t frac_ns = 0;
  if (m[7].matched) {
    std::string digits = m[7].str();
    digits.resize(9, '0');
    frac_ns = std::stoll(digits);
  }
  std::int64_t offset_s = 0;  // a time with no zone is taken as UTC, as the store keeps it
  if (m[8].matched && m[8].str() != "Z") {
    const std::string z = m[8].str();
    const int sign = z[0] == '-' ? -1 : 1;
    const std::string digits = z.substr(1, 2) + z.substr(z.size() - 2);
    const int oh = std::stoi(digits.substr(0, 2)), om = std::stoi(digits.substr(2, 2));
    if (oh > 23 || om > 59) return fail(text, "no such UTC offset");
    offset_s = sign * (oh * 3600 + om * 60);
  }
  const std::int64_t seconds =
      days_from_civil(year, static_cast<unsigned>(month), static_cast<unsigned>(day)) * 86400 +
      hour * 3600 + minute * 60 + second - offset_s;
  return {seconds * kSecond + frac_ns, {}};
}

std::int64_t now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

std::string format_time(std::int64_t stamp_ns) {
  const std::int64_t secs =
      stamp_ns >= 0 ? stamp_ns / kSecond : -((-stamp_ns + kSecond - 1) / kSecond);
  const std::int64_t millis = (stamp_ns - secs * kSecond) / 1000000;
  std::int64_t days = secs >= 0 ? secs / 86400 : -((-secs + 86399) / 86400);
  std::int64_t rem = secs - days * 86400;
  // civil_from_days (H. Hinnant)
  days += 719468;
  const std::int64_t era = (days >= 0 ? days : days - 146096) / 146097;
  const unsigned doe = static_cast<unsigned>(days - era * 146097);
  const unsigned yoe = (doe - doe / 1460 + doe / 36524 - doe / 146096) / 365;
  std::int64_t y = static_cast<std::int64_t>(yoe) + era * 400;
  const unsigned doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
  const unsigned mp = (5 * doy + 2) / 153;
  const unsigned d = doy - (153 * mp + 2) / 5 + 1;
  const unsigned mo = mp < 10 ? mp + 3 : mp - 9;
  y += mo <= 2;
  char buf[80];
  std::snprintf(buf, sizeof buf, "%04lld-%02u-%02uT%02lld:%02lld:%02lld.%03lldZ",
                static_cast<long long>(y), mo, d, static_cast<long long>(rem / 3600),
                static_cast<long long>((rem % 3600) / 60), static_cast<long long>(rem % 60),
                static_cast<long long>(millis));
  return buf;
}

}  // namespace metaroom::client
