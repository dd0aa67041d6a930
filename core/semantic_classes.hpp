#pragma once
// Detector class name -> semantic category (the semi-dynamic paper, seeds/001 section II-B):
// static objects never move (doors), semi-dynamic objects move only when something moves them
// (cardboard boxes, chairs, carts), dynamic objects move by themselves (people). The lists come
// from config (SemanticClassParams); names are compared case-insensitively after trimming.

#include "core/params.hpp"

#include <map>
#include <string>
#include <vector>

namespace metaroom {

enum class SemanticCategory {
  unknown,        ///< a class in none of the lists: its detections are ignored
  static_object,  ///< used for registration and for the map
  semi_dynamic,   ///< used for registration (unless carried), never for the map
  dynamic,        ///< never used
};

/// "static", "semi_dynamic", "dynamic" or "unknown".
const char* to_string(SemanticCategory category);

/// The parsed mapping. Build it with SemanticClasses::from_params; an empty mapping knows no class.
class SemanticClasses {
 public:
  struct Parsed;
  /// Parses the comma-separated lists. Errors (an empty name such as "box,,chair", a name in two
  /// lists) are reported in Parsed::error and leave the mapping empty.
  static Parsed from_params(const SemanticClassParams& params);
  /// The defaults of SemanticClassParams (cannot fail).
  static SemanticClasses defaults();

  SemanticCategory category(const std::string& class_name) const;
  std::size_t size() const { return by_name_.size(); }

 private:
  std::map<std::string, SemanticCategory> by_name_;
};

struct SemanticClasses::Parsed {
  SemanticClasses classes;
  std::string error;  ///< empty when the lists were valid
  bool ok() const { return error.empty(); }
};

/// Lower-cased, surrounding whitespace removed: how class names are compared.
std::string normalize_class_name(const std::string& name);

/// Splits "a, b,c" into normalized names; an empty element (",," or a trailing comma) is kept as
/// "" so that callers can reject it. An empty or all-blank string gives no names.
std::vector<std::string> split_class_list(const std::string& list);

}  // namespace metaroom
