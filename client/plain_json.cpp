#include "client/plain_json.hpp"

#include <charconv>
#include <cstdint>
#include <string>
#include <system_error>

namespace metaroom::client {

namespace {

constexpr int kMaxDepth = 256;

class Parser {
 public:
  Parser(const char* b, const char* e) : p_(b), end_(e) {}

  bool document(nlohmann::json& out) {
    if (!value(out, 0)) return false;
    skip();
    return p_ == end_;
  }

 private:
  void skip() {
    while (p_ != end_ && (*p_ == ' ' || *p_ == '\n' || *p_ == '\r' || *p_ == '\t')) ++p_;
  }
  bool literal(const char* word, std::size_t n) {
    if (static_cast<std::size_t>(end_ - p_) < n) return false;
    for (std::size_t i = 0; i < n; ++i)
      if (p_[i] != word[i]) return false;
    p_ += n;
    return true;
  }
  // A string without escapes of printable ASCII; p_ at the opening quote.
  bool string(std::string& out) {
    const char* s = ++p_;
    while (p_ != end_ && *p_ != '"') {
      const auto c = static_cast<unsigned char>(*p_);
      if (c < 0x20 || c >= 0x7f || c == '\\') return false;
      ++p_;
    }
    if (p_ == end_) return false;
    out.assign(s, p_);
    ++p_;
    return true;
  }
  static bool digit(char c) { return c >= '0' && c <= '9'; }
  // JSON's number grammar, then the type nlohmann gives it.
  bool number(nlohmann::json& out) {
    const char* s = p_;
    if (p_ != end_ && *p_ == '-') ++p_;
    if (p_ == end_) return false;
    if (*p_ == '0') {
      ++p_;
    } else if (digit(*p_)) {
      while (p_ != end_ && digit(*p_)) ++p_;
    } else {
      return false;
    }
    bool real = false;
    if (p_ != end_ && *p_ == '.') {
      real = true;
      ++p_;
      if (p_ == end_ || !digit(*p_)) return false;
      while (p_ != end_ && digit(*p_)) ++p_;
    }
    if (p_ != end_ && (*p_ == 'e' || *p_ == 'E')) {
      real = true;
      ++p_;
      if (p_ != end_ && (*p_ == '+' || *p_ == '-')) ++p_;
      if (p_ == end_ || !digit(*p_)) return false;
      while (p_ != end_ && digit(*p_)) ++p_;
    }
    if (!real) {
      if (*s == '-') {
        std::int64_t v = 0;
        const auto r = std::from_chars(s, p_, v);
        if (r.ec == std::errc() && r.ptr == p_) return out = v, true;
      } else {
        std::uint64_t v = 0;
        const auto r = std::from_chars(s, p_, v);
        if (r.ec == std::errc() && r.ptr == p_) return out = v, true;
      }
      // Out of range: nlohmann makes it a double; so do we.
    }
    double d = 0.0;
    const auto r = std::from_chars(s, p_, d);
    if (r.ec != std::errc() || r.ptr != p_) return false;
    out = d;
    return true;
  }
  bool value(nlohmann::json& out, int depth) {
    skip();
    if (p_ == end_ || depth > kMaxDepth) return false;
    switch (*p_) {
      case '{': {
        ++p_;
        out = nlohmann::json::object();
        auto& obj = *out.get_ptr<nlohmann::json::object_t*>();
        skip();
        if (p_ != end_ && *p_ == '}') return ++p_, true;
        std::string key;
        for (;;) {
          skip();
          if (p_ == end_ || *p_ != '"' || !string(key)) return false;
          skip();
          if (p_ == end_ || *p_ != ':') return false;
          ++p_;
          if (!value(obj[key], depth + 1)) return false;
          skip();
          if (p_ == end_) return false;
          if (*p_ == ',') {
            ++p_;
            continue;
          }
          if (*p_ == '}') return ++p_, true;
          return false;
        }
      }
      case '[': {
        ++p_;
        out = nlohmann::json::array();
        auto& arr = *out.get_ptr<nlohmann::json::array_t*>();
        skip();
        if (p_ != end_ && *p_ == ']') return ++p_, true;
        for (;;) {
          arr.emplace_back();
          if (!value(arr.back(), depth + 1)) return false;
          skip();
          if (p_ == end_) return false;
          if (*p_ == ',') {
            ++p_;
            continue;
          }
          if (*p_ == ']') return ++p_, true;
          return false;
        }
      }
      case '"': {
        std::string s;
        if (!string(s)) return false;
        out = std::move(s);
        return true;
      }
      case 't':
        return literal("true", 4) && (out = true, true);
      case 'f':
        return literal("false", 5) && (out = false, true);
      case 'n':
        return literal("null", 4) && (out = nullptr, true);
      default:
        return number(out);
    }
  }

  const char* p_;
  const char* end_;
};

}  // namespace

bool parse_plain_json(const char* begin, const char* end, nlohmann::json& out) {
  return Parser(begin, end).document(out);
}

}  // namespace metaroom::client
