#pragma once
// A fast parser for the replies the query service writes (client/query_client.cpp): JSON whose
// strings are printable ASCII without escapes, which is what object pages and trajectories are.
// It builds exactly the nlohmann::json that nlohmann::json::parse builds from the same text
// (non-negative integers unsigned, negative ones signed, the rest double, correctly rounded; the
// last of duplicate keys wins), without nlohmann's character-by-character lexer: on an objects
// page it takes about half the time (bench/BENCHMARKS.md, "Query API", session 5). Anything
// else (an escape, a byte outside printable ASCII, a number out of range, invalid JSON) makes it
// return false, and the caller parses with nlohmann::json::parse, which then also reports the
// error.

#include <nlohmann/json.hpp>

#include <cstddef>

namespace metaroom::client {

/// Parses [begin, end) into `out`; false (out unspecified) when the text is not plain JSON as
/// above.
bool parse_plain_json(const char* begin, const char* end, nlohmann::json& out);

}  // namespace metaroom::client
