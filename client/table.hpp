#pragma once
// Plain text tables for metaroomctl: a header row, aligned columns, JSON values formatted for
// people (integers as is, reals with 3 decimals, vectors as "x, y, z", null as "-").

#include <nlohmann/json.hpp>

#include <ostream>
#include <string>
#include <vector>

namespace metaroom::client {

std::string cell(const nlohmann::json& v);

struct Column {
  std::string header;
  std::string key;  ///< JSON pointer into each row ("/box/extents") or a plain key
};

/// Prints rows (JSON objects) as a table; "(none)" when there are no rows.
void print_table(std::ostream& out, const std::vector<Column>& columns, const nlohmann::json& rows);

/// Prints an object as "key: value" lines (nested objects indented).
void print_fields(std::ostream& out, const nlohmann::json& object, int indent = 0);

}  // namespace metaroom::client
