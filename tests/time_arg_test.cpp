#include "client/time_arg.hpp"

#include <gtest/gtest.h>

namespace {

using metaroom::client::format_time;
using metaroom::client::parse_time_arg;

constexpr std::int64_t kS = 1000000000LL;
// 2026-12-13T07:36:35Z
constexpr std::int64_t kNow = 1797147395LL * kS;

TEST(TimeArg, Iso8601InUtcParsesToTheRightInstant) {
  EXPECT_EQ(*parse_time_arg("1970-01-01T00:00:00Z", kNow).stamp_ns, 0);
  EXPECT_EQ(*parse_time_arg("2026-12-13T07:36:35Z", kNow).stamp_ns, kNow);
  EXPECT_EQ(*parse_time_arg("2026-12-13 07:36:35", kNow).stamp_ns, kNow);
  EXPECT_EQ(*parse_time_arg("2026-12-13T07:36:35.5Z", kNow).stamp_ns, kNow + kS / 2);
  EXPECT_EQ(*parse_time_arg("2024-02-29", kNow).stamp_ns, 1709164800LL * kS);
}

TEST(TimeArg, OffsetsAreConvertedToUtc) {
  EXPECT_EQ(*parse_time_arg("2026-12-13T09:36:35+02:00", kNow).stamp_ns, kNow);
  EXPECT_EQ(*parse_time_arg("2026-12-13T02:36:35-0500", kNow).stamp_ns, kNow);
}

TEST(TimeArg, RelativeFormsCountBackFromNow) {
  EXPECT_EQ(*parse_time_arg("now", kNow).stamp_ns, kNow);
  EXPECT_EQ(*parse_time_arg("90s", kNow).stamp_ns, kNow - 90 * kS);
  EXPECT_EQ(*parse_time_arg("2h", kNow).stamp_ns, kNow - 7200 * kS);
  EXPECT_EQ(*parse_time_arg("3d", kNow).stamp_ns, kNow - 3 * 86400 * kS);
  EXPECT_EQ(*parse_time_arg("1w", kNow).stamp_ns, kNow - 7 * 86400 * kS);
  EXPECT_EQ(*parse_time_arg("today", kNow).stamp_ns, *parse_time_arg("2026-12-13", kNow).stamp_ns);
  EXPECT_EQ(*parse_time_arg("yesterday", kNow).stamp_ns,
            *parse_time_arg("2026-12-12", kNow).stamp_ns);
}

TEST(TimeArg, BadTextIsAnErrorThatQuotesIt) {
  for (const char* bad : {"", "tomorrow", "2h ago", "2026-13-01", "2026-02-30", "2026-12-13T25:00",
                          "-3d", "2026-12-13T07:00+25:00", "12/13/2026"}) {
    const auto r = parse_time_arg(bad, kNow);
    EXPECT_FALSE(r.stamp_ns.has_value()) << bad;
    EXPECT_NE(r.error.find(std::string("'") + bad + "'"), std::string::npos) << r.error;
  }
}

TEST(TimeArg, FormatAndParseAreInverse) {
  for (std::int64_t t : {std::int64_t{0}, kNow, std::int64_t{kNow + 123 * 1000000LL},
                         std::int64_t{951782400LL * kS}}) {
    EXPECT_EQ(*parse_time_arg(format_time(t), kNow).stamp_ns, t) << format_time(t);
  }
  EXPECT_EQ(format_time(kNow), "2026-12-13T07:36:35.000Z");
}

}  // namespace
