#include "aislib/rig/schema.h"

#include <algorithm>
#include <nlohmann/json.hpp>
#include <limits>
#include <set>
#include <stdexcept>

namespace aislib::rig {

int attribute_width(AttributeKind kind) {
  switch (kind) {
    case AttributeKind::kTranslation:
      return 3;
    case AttributeKind::kRotation:
      return 6;
    case AttributeKind::kScale:
      return 3;
    case AttributeKind::kScalar:
      return 1;
    case AttributeKind::kDiscrete:
      return 0;
  }
  return 0;
}

const char* to_string(AttributeKind kind) {
  switch (kind) {
    case AttributeKind::kTranslation:
      return "translation";
    case AttributeKind::kRotation:
      return "rotation";
    case AttributeKind::kScale:
      return "scale";
    case AttributeKind::kScalar:
      return "scalar";
    case AttributeKind::kDiscrete:
      return "discrete";
  }
  return "?";
}

AttributeKind parse_attribute_kind(const std::string& name) {
  for (auto kind : {AttributeKind::kTranslation, AttributeKind::kRotation, AttributeKind::kScale,
                    AttributeKind::kScalar, AttributeKind::kDiscrete}) {
    if (name == to_string(kind)) return kind;
  }
  throw std::invalid_argument("unknown attribute kind '" + name +
                              "' (known: translation, rotation, scale, scalar, discrete)");
}

std::string slot_list_problem(const std::vector<int64_t>& slots, int64_t pose_dim) {
  for (size_t i = 0; i < slots.size(); ++i) {
    if (slots[i] < 0 || slots[i] >= pose_dim || (i > 0 && slots[i] <= slots[i - 1])) {
      return "slots must be increasing slots of [0, " + std::to_string(pose_dim) + "), got " +
             std::to_string(slots[i]) + " at " + std::to_string(i);
    }
  }
  return "";
}

RigSchema::RigSchema(std::vector<Controller> controllers) {
  for (auto& c : controllers) add_controller(std::move(c));
}

void RigSchema::add_controller(Controller controller) {
  if (find_controller(controller.name) >= 0) {
    throw std::invalid_argument("duplicate controller '" + controller.name + "'");
  }
  std::set<std::string> names;
  for (const auto& a : controller.attributes) {
    if (!names.insert(a.name).second) {
      throw std::invalid_argument("duplicate attribute '" + a.name + "' on controller '" +
                                  controller.name + "'");
    }
    if (a.kind == AttributeKind::kDiscrete && a.num_states < 1) {
      throw std::invalid_argument("discrete attribute '" + controller.name + "." + a.name +
                                  "' needs num_states >= 1");
    }
  }
  controllers_.push_back(std::move(controller));
  rebuild_layout();
}

void RigSchema::rebuild_layout() {
  slices_.clear();
  discrete_.clear();
  int offset = 0;
  for (int c = 0; c < static_cast<int>(controllers_.size()); ++c) {
    const auto& attrs = controllers_[c].attributes;
    for (int a = 0; a < static_cast<int>(attrs.size()); ++a) {
      if (attrs[a].kind == AttributeKind::kDiscrete) {
        discrete_.push_back({c, a, static_cast<int>(discrete_.size())});
        continue;
      }
      const int width = attribute_width(attrs[a].kind);
      slices_.push_back({c, a, offset, width, attrs[a].kind});
      offset += width;
    }
  }
  pose_dim_ = offset;
}

std::vector<int> RigSchema::rotation_offsets() const {
  std::vector<int> out;
  for (const auto& s : slices_) {
    if (s.kind == AttributeKind::kRotation) out.push_back(s.offset);
  }
  return out;
}

std::vector<bool> RigSchema::rotation_mask() const {
  std::vector<bool> out(pose_dim_, false);
  for (const auto& s : slices_) {
    if (s.kind == AttributeKind::kRotation) std::fill_n(out.begin() + s.offset, s.width, true);
  }
  return out;
}

std::vector<bool> RigSchema::normalised_mask() const {
  std::vector<bool> out(pose_dim_, false);
  for (const auto& s : slices_) {
    if (s.kind == AttributeKind::kTranslation || s.kind == AttributeKind::kScale) {
      std::fill_n(out.begin() + s.offset, s.width, true);
    }
  }
  return out;
}

std::vector<std::string> RigSchema::dimension_names() const {
  std::vector<std::string> out;
  out.reserve(pose_dim_);
  for (const auto& s : slices_) {
    const std::string base = controllers_[s.controller].name + "." +
                             controllers_[s.controller].attributes[s.attribute].name;
    for (int i = 0; i < s.width; ++i) out.push_back(base + "[" + std::to_string(i) + "]");
  }
  return out;
}

std::vector<std::string> RigSchema::attribute_names(const std::vector<int64_t>& slots) const {
  std::vector<bool> listed(pose_dim_, false);
  for (int64_t d : slots) {
    if (d >= 0 && d < pose_dim_) listed[d] = true;
  }
  std::vector<std::string> out;
  for (const auto& s : slices_) {
    std::string axes;
    int count = 0;
    for (int i = 0; i < s.width; ++i) {
      if (!listed[s.offset + i]) continue;
      axes += (count++ ? "," : "") + std::to_string(i);
    }
    if (count == 0) continue;
    std::string name = controllers_[s.controller].name + "." +
                       controllers_[s.controller].attributes[s.attribute].name;
    out.push_back(count == s.width ? name : name + "[" + axes + "]");
  }
  return out;
}

int RigSchema::find_controller(const std::string& name) const {
  for (int c = 0; c < static_cast<int>(controllers_.size()); ++c) {
    if (controllers_[c].name == name) return c;
  }
  return -1;
}

const PoseSlice& RigSchema::slice(const std::string& controller,
                                  const std::string& attribute) const {
  const int c = find_controller(controller);
  for (const auto& s : slices_) {
    if (s.controller == c && controllers_[c].attributes[s.attribute].name == attribute) return s;
  }
  throw std::out_of_range("rig has no continuous attribute '" + attribute + "' on controller '" +
                          controller + "'");
}

std::string RigSchema::difference(const RigSchema& other) const {
  std::vector<std::string> missing, extra, changed;
  for (const auto& c : other.controllers_) {
    const int i = find_controller(c.name);
    if (i < 0) {
      missing.push_back(c.name);
      continue;
    }
    const auto& mine = controllers_[i].attributes;
    bool same = mine.size() == c.attributes.size();
    for (size_t a = 0; same && a < mine.size(); ++a) {
      same = mine[a].name == c.attributes[a].name && mine[a].kind == c.attributes[a].kind &&
             mine[a].num_states == c.attributes[a].num_states;
    }
    if (!same) changed.push_back(c.name);
  }
  for (const auto& c : controllers_) {
    if (other.find_controller(c.name) < 0) extra.push_back(c.name);
  }
  auto join = [](const std::vector<std::string>& v) {
    std::string s;
    for (const auto& x : v) s += (s.empty() ? "" : ", ") + x;
    return s;
  };
  std::string out;
  auto add = [&](const char* what, const std::vector<std::string>& v) {
    if (v.empty()) return;
    if (!out.empty()) out += "; ";
    out += std::string(what) + ": " + join(v);
  };
  // "missing" = in `other` (the reference) but not here; "extra" = here but not in `other`.
  add("missing controllers", missing);
  add("extra controllers", extra);
  add("controllers with different attributes", changed);
  if (out.empty()) {
    // Same sets; the order still matters for the layout of p.
    for (size_t c = 0; c < controllers_.size(); ++c) {
      if (controllers_[c].name != other.controllers_[c].name) {
        return "controller order differs at position " + std::to_string(c) + " ('" +
               controllers_[c].name + "' vs '" + other.controllers_[c].name + "')";
      }
    }
  }
  return out;
}

nlohmann::json RigSchema::to_json() const {
  nlohmann::json cs = nlohmann::json::array();
  for (const auto& c : controllers_) {
    nlohmann::json attrs = nlohmann::json::array();
    for (const auto& a : c.attributes) {
      nlohmann::json ja = {{"name", a.name}, {"kind", to_string(a.kind)}};
      if (a.kind == AttributeKind::kDiscrete) ja["num_states"] = a.num_states;
      attrs.push_back(ja);
    }
    cs.push_back({{"name", c.name}, {"attributes", attrs}});
  }
  return {{"controllers", cs}, {"pose_dim", pose_dim_}};
}

namespace {
/// A JSON integer that fits an int; a float such as 1e300 would make get<int>() undefined.
int json_int(const nlohmann::json& j, const char* what) {
  if (!j.is_number_integer() || j.get<int64_t>() < std::numeric_limits<int>::min() ||
      (j.is_number_unsigned() ? j.get<uint64_t>() > static_cast<uint64_t>(std::numeric_limits<int>::max())
                              : j.get<int64_t>() > std::numeric_limits<int>::max())) {
    throw std::invalid_argument(std::string("malformed rig schema: ") + what + " must be an integer, got " +
                                j.dump());
  }
  return static_cast<int>(j.get<int64_t>());
}
}  // namespace

RigSchema RigSchema::from_json(const nlohmann::json& j) {
  RigSchema schema;
  try {
    for (const auto& jc : j.at("controllers")) {
      Controller c;
      c.name = jc.at("name").get<std::string>();
      for (const auto& ja : jc.at("attributes")) {
        Attribute a;
        a.name = ja.at("name").get<std::string>();
        a.kind = parse_attribute_kind(ja.at("kind").get<std::string>());
        if (ja.contains("num_states")) a.num_states = json_int(ja.at("num_states"), "num_states");
        c.attributes.push_back(a);
      }
      schema.add_controller(std::move(c));
    }
  } catch (const nlohmann::json::exception& e) {
    throw std::invalid_argument(std::string("malformed rig schema: ") + e.what());
  }
  if (j.contains("pose_dim") && json_int(j.at("pose_dim"), "pose_dim") != schema.pose_dim()) {
    throw std::invalid_argument("rig schema declares pose_dim " +
                                std::to_string(json_int(j.at("pose_dim"), "pose_dim")) +
                                " but its controllers give " + std::to_string(schema.pose_dim()));
  }
  return schema;
}

}  // namespace aislib::rig
