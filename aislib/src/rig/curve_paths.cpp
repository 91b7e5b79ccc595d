#include "aislib/rig/curve_paths.h"

#include <algorithm>
#include <cctype>

namespace aislib::rig {

int default_root_controller(const RigSchema& schema) {
  auto translates = [](const Controller& ctrl) {
    return std::any_of(ctrl.attributes.begin(), ctrl.attributes.end(),
                       [](const Attribute& a) { return a.kind == AttributeKind::kTranslation; });
  };
  const int object = schema.find_controller(kObjectController);
  if (object >= 0 && translates(schema.controllers()[object])) return object;
  // Controllers are sorted by name, so a rig without "Root" gets an arbitrary one.
  int first = -1;
  for (int c = 0; c < static_cast<int>(schema.controllers().size()); ++c) {
    const auto& ctrl = schema.controllers()[c];
    if (!translates(ctrl)) continue;
    std::string lower = ctrl.name;
    std::transform(lower.begin(), lower.end(), lower.begin(),
                   [](unsigned char ch) { return std::tolower(ch); });
    if (lower == "root") return c;
    if (first < 0) first = c;
  }
  return first;
}

std::string curve_data_path(const std::string& controller, const std::string& property,
                            bool custom) {
  if (controller == kObjectController) return custom ? "[\"" + property + "\"]" : property;
  const std::string bone = "pose.bones[\"" + controller + "\"]";
  return custom ? bone + "[\"" + property + "\"]" : bone + "." + property;
}

}  // namespace aislib::rig
