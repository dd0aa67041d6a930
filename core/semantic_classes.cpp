#include "core/semantic_classes.hpp"

#include <cctype>
#include <utility>

namespace metaroom {

const char* to_string(SemanticCategory category) {
  switch (category) {
    case SemanticCategory::static_object:
      return "static";
    case SemanticCategory::semi_dynamic:
      return "semi_dynamic";
    case SemanticCategory::dynamic:
      return "dynamic";
    case SemanticCategory::unknown:
      break;
  }
  return "unknown";
}

std::string normalize_class_name(const std::string& name) {
  std::size_t begin = 0;
  std::size_t end = name.size();
  while (begin < end && std::isspace(static_cast<unsigned char>(name[begin]))) ++begin;
  while (end > begin && std::isspace(static_cast<unsigned char>(name[end - 1]))) --end;
  std::string out = name.substr(begin, end - begin);
  for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

std::vector<std::string> split_class_list(const std::string& list) {
  std::vector<std::string> names;
  if (normalize_class_name(list).empty()) return names;
  std::size_t start = 0;
  while (true) {
    const std::size_t comma = list.find(',', start);
    names.push_back(normalize_class_name(list.substr(start, comma - start)));
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return names;
}

SemanticClasses::Parsed SemanticClasses::from_params(const SemanticClassParams& params) {
  Parsed parsed;
  const std::pair<const std::string*, SemanticCategory> lists[] = {
      {&params.static_classes, SemanticCategory::static_object},
      {&params.semi_dynamic_classes, SemanticCategory::semi_dynamic},
      {&params.dynamic_classes, SemanticCategory::dynamic},
  };
  SemanticClasses classes;
  for (const auto& [list, category] : lists) {
    for (const std::string& name : split_class_list(*list)) {
      if (name.empty()) {
        parsed.error = std::string("empty class name in the ") + to_string(category) + " list \"" +
                       *list + "\"";
        return parsed;
      }
      const auto [it, inserted] = classes.by_name_.emplace(name, category);
      if (!inserted && it->second != category) {
        parsed.error = "class \"" + name + "\" is listed as both " + to_string(it->second) +
                       " and " + to_string(category);
        return parsed;
      }
    }
  }
  parsed.classes = std::move(classes);
  return parsed;
}

SemanticClasses SemanticClasses::defaults() { return from_params(SemanticClassParams{}).classes; }

SemanticCategory SemanticClasses::category(const std::string& class_name) const {
  const auto it = by_name_.find(normalize_class_name(class_name));
  return it == by_name_.end() ? SemanticCategory::unknown : it->second;
}

}  // namespace metaroom
