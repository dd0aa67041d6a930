// The client's plain-JSON parser (client/plain_json.hpp) builds exactly the tree nlohmann's parse
// builds (types included: unsigned, signed, double) for the query engine's answers and for
// generated documents, and declines (returns false) whatever it does not handle, so that
// nlohmann parses it instead.

#include "client/plain_json.hpp"
#include "client/query_engine.hpp"
#include "query_fixture.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <random>
#include <string>

namespace fs = std::filesystem;
using metaroom::client::parse_plain_json;
using nlohmann::json;

namespace {

/// Same value and same type at every node (nlohmann's == calls 5u and 5 equal).
void expect_identical(const json& a, const json& b, const std::string& where = "$") {
  ASSERT_EQ(a.type(), b.type()) << where;
  if (a.is_object()) {
    ASSERT_EQ(a.size(), b.size()) << where;
    for (auto it = a.begin(); it != a.end(); ++it) {
      ASSERT_TRUE(b.contains(it.key())) << where << "." << it.key();
      expect_identical(it.value(), b.at(it.key()), where + "." + it.key());
    }
  } else if (a.is_array()) {
    ASSERT_EQ(a.size(), b.size()) << where;
    for (std::size_t i = 0; i < a.size(); ++i)
      expect_identical(a[i], b[i], where + "[" + std::to_string(i) + "]");
  } else {
    EXPECT_EQ(a, b) << where;
    EXPECT_EQ(a.dump(), b.dump()) << where;
  }
}

/// Parses `text` both ways; the plain parser must accept it.
void expect_parses_as_nlohmann(const std::string& text) {
  json plain;
  ASSERT_TRUE(parse_plain_json(text.data(), text.data() + text.size(), plain)) << text;
  expect_identical(json::parse(text), plain);
}

bool plain_accepts(const std::string& text) {
  json j;
  return parse_plain_json(text.data(), text.data() + text.size(), j);
}

json random_value(std::mt19937& rng, int depth) {
  std::uniform_int_distribution<int> kind(0, depth > 3 ? 5 : 7);
  std::uniform_real_distribution<double> real(-1e6, 1e6);
  std::uniform_int_distribution<std::int64_t> integer(-(1LL << 62), 1LL << 62);
  switch (kind(rng)) {
    case 0:
      return nullptr;
    case 1:
      return rng() % 2 == 0;
    case 2:
      return integer(rng);
    case 3:
      return real(rng) * std::pow(10.0, static_cast<int>(rng() % 40) - 20);
    case 4:
      return static_cast<std::uint64_t>(rng()) << 32 | rng();
    case 5:
      return "key " + std::to_string(rng() % 1000) + " ~!@#$%^&*()_+{}[]:;'<>,.?/";
    case 6: {
      json a = json::array();
      for (int i = rng() % 6; i > 0; --i) a.push_back(random_value(rng, depth + 1));
      return a;
    }
    default: {
      json o = json::object();
      for (int i = rng() % 6; i > 0; --i)
        o["k" + std::to_string(rng() % 10)] = random_value(rng, depth + 1);
      return o;
    }
  }
}

}  // namespace

TEST(PlainJson, TheEnginesAnswersParseAsNlohmannParsesThem) {
  const fs::path dir = fs::temp_directory_path() / "plain_json_test";
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string path = (dir / "q.db").string();
  metaroom::qtest::build_query_fixture(path);
  auto store = metaroom::storage::Store::open_read_only(path);
  metaroom::query::QueryEngine engine(store);
  int answers = 0;
  for (const auto& [kind, params] :
       std::vector<std::pair<std::string, json>>{{"rooms", json::object()},
                                                 {"status", json::object()},
                                                 {"history", {{"room", "kitchen"}}},
                                                 {"observations", {{"room", "kitchen"}}},
                                                 {"objects", {{"room", "kitchen"}}},
                                                 {"objects", {{"track", 1}}},
                                                 {"tracks", json::object()},
                                                 {"trajectory", {{"track", 1}}},
                                                 {"changes", {{"room", "kitchen"}}},
                                                 {"anomalies", json::object()}}) {
    const auto r = engine.run_text(kind, params.dump());
    ASSERT_EQ(r.status, metaroom::query::Status::ok) << kind << ": " << r.error;
    // Answers with escaped or non-ASCII strings are the fallback's; the rest must be accepted.
    json plain;
    if (parse_plain_json(r.results_text.data(), r.results_text.data() + r.results_text.size(),
                         plain)) {
      expect_identical(json::parse(r.results_text), plain);
      ++answers;
    }
  }
  EXPECT_GE(answers, 8);  // at least the listings, pages and trajectories
  fs::remove_all(dir);
}

TEST(PlainJson, NumbersGetNlohmannsTypesAndValues) {
  for (const char* text :
       {"0", "-0", "7", "-7", "1.5", "-0.0", "1e5", "1E-5", "-12.5e+3", "0.1", "5e-324",
        "1.7976931348623157e308", "2.2250738585072014e-308", "18446744073709551615",
        "18446744073709551616", "-9223372036854775808", "-9223372036854775809",
        "123456789012345678901234567890", "[0.30000000000000004,1e-7,100,-1]"})
    expect_parses_as_nlohmann(text);
}

TEST(PlainJson, GeneratedDocumentsParseAsNlohmannParsesThem) {
  std::mt19937 rng(3);
  for (int i = 0; i < 300; ++i) {
    const json doc = random_value(rng, 0);
    expect_parses_as_nlohmann(doc.dump());
    expect_parses_as_nlohmann(doc.dump(2));  // whitespace
  }
  expect_parses_as_nlohmann(R"({"a":1,"a":2})");  // the last duplicate wins, as in nlohmann
  expect_parses_as_nlohmann(" { } ");
  expect_parses_as_nlohmann("[[],{},[[]]]");
}

TEST(PlainJson, WhatItDoesNotHandleIsDeclinedForNlohmann) {
  // Escapes and non-ASCII: valid JSON, left to nlohmann.
  EXPECT_FALSE(plain_accepts(R"({"a":"line\nbreak"})"));
  EXPECT_FALSE(plain_accepts("{\"a\":\"caf\xc3\xa9\"}"));
  EXPECT_FALSE(plain_accepts("[1e400]"));  // out of a double's range
  // Not JSON at all: declined here, and nlohmann reports it.
  for (const char* bad : {"", "[1,]", "{\"a\" 1}", "01", "1.", ".5", "-", "tru", "[1] x", "\"open",
                          "{\"a\":1", "[", "{,}", "+1", "nul", "[1 2]"}) {
    EXPECT_FALSE(plain_accepts(bad)) << bad;
    EXPECT_TRUE(json::parse(bad, nullptr, false).is_discarded()) << bad;
  }
}
