#include "client/table.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace metaroom::client {

std::string cell(const nlohmann::json& v) {
  if (v.is_null()) return "-";
  if (v.is_string()) return v.get<std::string>().empty() ? "-" : v.get<std::string>();
  if (v.is_boolean()) return v.get<bool>() ? "yes" : "no";
  if (v.is_number_integer()) return std::to_string(v.get<std::int64_t>());
  if (v.is_number_float()) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.3f", v.get<double>());
    return buf;
  }
  if (v.is_array()) {
    std::string s;
    for (const auto& e : v) s += (s.empty() ? "" : ", ") + cell(e);
    return s;
  }
  return v.dump();
}

void print_table(std::ostream& out, const std::vector<Column>& columns,
                 const nlohmann::json& rows) {
  if (!rows.is_array() || rows.empty()) {
    out << "(none)\n";
    return;
  }
  std::vector<std::vector<std::string>> cells;
  std::vector<std::size_t> width;
  for (const auto& c : columns) width.push_back(c.header.size());
  for (const auto& r : rows) {
    std::vector<std::string> line;
    for (std::size_t i = 0; i < columns.size(); ++i) {
      const std::string& k = columns[i].key;
      const auto ptr = nlohmann::json::json_pointer(k.front() == '/' ? k : "/" + k);
      line.push_back(r.contains(ptr) ? cell(r.at(ptr)) : "-");
      width[i] = std::max(width[i], line.back().size());
    }
    cells.push_back(std::move(line));
  }
  auto emit = [&](const std::vector<std::string>& line) {
    std::string s;
    for (std::size_t i = 0; i < line.size(); ++i) {
      s += line[i];
      if (i + 1 < line.size()) s += std::string(width[i] - line[i].size() + 2, ' ');
    }
    out << s << '\n';
  };
  std::vector<std::string> head;
  for (const auto& c : columns) head.push_back(c.header);
  emit(head);
  for (const auto& line : cells) emit(line);
}

void print_fields(std::ostream& out, const nlohmann::json& object, int indent) {
  for (const auto& [key, value] : object.items()) {
    out << std::string(static_cast<std::size_t>(indent), ' ') << key << ':';
    if (value.is_object()) {
      out << '\n';
      print_fields(out, value, indent + 2);
    } else {
      out << ' ' << cell(value) << '\n';
    }
  }
}

}  // namespace metaroom::client
