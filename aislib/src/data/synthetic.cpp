#include "aislib/data/synthetic.h"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "aislib/core/error.h"
#include "aislib/core/threads.h"
#include "aislib/rig/curve_paths.h"
#include "aislib/schedules/rng.h"

namespace aislib::data {

using rig::AttributeKind;
using schedules::Rng;

// ---------------------------------------------------------------------------------------------
// Style and options

SyntheticStyle SyntheticStyle::preset(const std::string& name) {
  SyntheticStyle s;
  if (name == "studio") return s;
  if (name == "snappy") {
    // A second character: snappier eases, longer holds, more anticipation, overshoot and drag.
    s.snappiness = 0.95;
    s.hold_prob = 0.75;
    s.hold_scale = 1.6;
    s.anticipation_prob = 0.7;
    s.anticipation = 0.22;
    s.overshoot_prob = 0.8;
    s.overshoot = 0.2;
    s.overlap = 1.5;
    s.breakdown_prob = 0.5;
    return s;
  }
  throw core::Error(core::ErrorClass::kConfig,
                    fmt::format("unknown synthetic style '{}' (known: {})", name,
                                fmt::join(preset_names(), ", ")));
}

std::vector<std::string> SyntheticStyle::preset_names() { return {"snappy", "studio"}; }

void SyntheticStyle::validate(std::vector<std::string>& errors) const {
  auto prob = [&](const char* field, double p) {
    if (!(p >= 0 && p <= 1))
      errors.push_back(fmt::format("style.{} must be in [0, 1] (got {})", field, p));
  };
  auto nonneg = [&](const char* field, double v) {
    if (!(v >= 0)) errors.push_back(fmt::format("style.{} must be >= 0 (got {})", field, v));
  };
  if (gap_min < 3 || gap_max < gap_min) {
    errors.push_back(
        fmt::format("style.gap_min must be >= 3 and <= gap_max (got {} and {})", gap_min, gap_max));
  }
  if (gap_limit < gap_max) {
    errors.push_back(fmt::format("style.gap_limit must be >= gap_max (got {})", gap_limit));
  }
  prob("long_gap_prob", long_gap_prob);
  nonneg("long_gap_mean", long_gap_mean);
  prob("hold_prob", hold_prob);
  if (!(hold_scale > 0))
    errors.push_back(fmt::format("style.hold_scale must be > 0 (got {})", hold_scale));
  nonneg("hold_drift", hold_drift);
  nonneg("pose_variation", pose_variation);
  prob("partial_move_prob", partial_move_prob);
  prob("travel_prob", travel_prob);
  prob("turn_prob", turn_prob);
  prob("snappiness", snappiness);
  nonneg("large_move", large_move);
  prob("anticipation_prob", anticipation_prob);
  nonneg("anticipation", anticipation);
  prob("overshoot_prob", overshoot_prob);
  nonneg("overshoot", overshoot);
  if (settle_min < 1 || settle_max < settle_min) {
    errors.push_back(fmt::format("style.settle_min must be >= 1 and <= settle_max (got {} and {})",
                                 settle_min, settle_max));
  }
  prob("breakdown_prob", breakdown_prob);
  if (breakdown_min_gap < 2) {
    errors.push_back(
        fmt::format("style.breakdown_min_gap must be >= 2 (got {})", breakdown_min_gap));
  }
  nonneg("breakdown_arc", breakdown_arc);
  nonneg("overlap", overlap);
  prob("linear_curve_prob", linear_curve_prob);
  prob("constant_curve_prob", constant_curve_prob);
  if (linear_curve_prob + constant_curve_prob > 1) {
    errors.push_back("style.linear_curve_prob + constant_curve_prob must be <= 1");
  }
  prob("linear_key_prob", linear_key_prob);
  prob("finger_change_prob", finger_change_prob);
  prob("face_change_prob", face_change_prob);
  prob("slider_change_prob", slider_change_prob);
  prob("ik_switch_prob", ik_switch_prob);
  prob("face_switch_prob", face_switch_prob);
}

// One list of the fields, used by both JSON directions.
#define AISLIB_STYLE_FIELDS(X)                                                                     \
  X(gap_min)                                                                                       \
  X(gap_max)                                                                                       \
  X(long_gap_prob)                                                                                 \
  X(long_gap_mean)                                                                                 \
  X(gap_limit) X(hold_prob) X(hold_scale) X(hold_drift) X(pose_variation) X(partial_move_prob)     \
      X(travel_prob) X(turn_prob) X(snappiness) X(large_move) X(anticipation_prob) X(anticipation) \
          X(overshoot_prob) X(overshoot) X(settle_min) X(settle_max) X(breakdown_prob)             \
              X(breakdown_min_gap) X(breakdown_arc) X(overlap) X(linear_curve_prob)                \
                  X(constant_curve_prob) X(linear_key_prob) X(finger_change_prob)                  \
                      X(face_change_prob) X(ik_switch_prob) X(face_switch_prob)

nlohmann::json SyntheticStyle::to_json() const {
  nlohmann::json j;
#define X(field) j[#field] = field;
  AISLIB_STYLE_FIELDS(X)
#undef X
  return j;
}

SyntheticStyle SyntheticStyle::from_json(const nlohmann::json& j) {
  SyntheticStyle s;
#define X(field) \
  if (j.contains(#field)) j.at(#field).get_to(s.field);
  AISLIB_STYLE_FIELDS(X)
#undef X
  return s;
}

void SyntheticOptions::validate() const {
  std::vector<std::string> errors;
  if (pose_dim < 45) {
    errors.push_back(fmt::format("pose_dim must be >= 45, the core body (got {})", pose_dim));
  }
  if (!(fps > 0)) errors.push_back(fmt::format("fps must be > 0 (got {})", fps));
  if (min_frames < 2 || max_frames < min_frames) {
    errors.push_back(fmt::format("min_frames must be >= 2 and <= max_frames (got {} and {})",
                                 min_frames, max_frames));
  }
  if (library_size < 2)
    errors.push_back(fmt::format("library_size must be >= 2 (got {})", library_size));
  if (name_prefix.empty()) errors.push_back("name_prefix must not be empty");
  style.validate(errors);
  if (!errors.empty()) {
    throw core::Error(core::ErrorClass::kConfig,
                      fmt::format("invalid synthetic options: {}", fmt::join(errors, "; ")));
  }
}

nlohmann::json SyntheticOptions::to_json() const {
  return {{"pose_dim", pose_dim},         {"fps", fps},
          {"min_frames", min_frames},     {"max_frames", max_frames},
          {"library_size", library_size}, {"character_seed", character_seed},
          {"name_prefix", name_prefix},   {"style", style.to_json()}};
}

SyntheticOptions SyntheticOptions::from_json(const nlohmann::json& j) {
  SyntheticOptions o;
  if (j.contains("pose_dim")) j.at("pose_dim").get_to(o.pose_dim);
  if (j.contains("fps")) j.at("fps").get_to(o.fps);
  if (j.contains("min_frames")) j.at("min_frames").get_to(o.min_frames);
  if (j.contains("max_frames")) j.at("max_frames").get_to(o.max_frames);
  if (j.contains("library_size")) j.at("library_size").get_to(o.library_size);
  if (j.contains("character_seed")) j.at("character_seed").get_to(o.character_seed);
  if (j.contains("name_prefix")) j.at("name_prefix").get_to(o.name_prefix);
  if (j.contains("style")) o.style = SyntheticStyle::from_json(j.at("style"));
  return o;
}

// ---------------------------------------------------------------------------------------------
// The rig

namespace {

/// Body parts: each has its own delay (overlapping action), overshoot gain and hold drift.
enum Group : int {
  kRoot,
  kTorso,
  kHead,
  kArmL,
  kArmR,
  kHandL,
  kHandR,
  kLegL,
  kLegR,
  kFingersL,
  kFingersR,
  kFace,
  kSecondary,
  kGroupCount
};

struct GroupInfo {
  double delay;  ///< frames (times style.overlap) this part trails the block timing
  double gain;   ///< anticipation / overshoot amount relative to the style's
  bool body;     ///< counts for the size of a move, drifts in moving holds, joins partial moves
};

constexpr GroupInfo kGroupInfo[kGroupCount] = {
    {0, 0.4, false},  // root
    {0, 0.8, true},   // torso
    {1, 1.0, true},   // head
    {1, 1.2, true},   // arm L
    {1, 1.2, true},   // arm R
    {2, 1.4, true},   // hand L
    {2, 1.4, true},   // hand R
    {0, 0.6, true},   // leg L
    {0, 0.6, true},   // leg R
    {2, 1.5, false},  // fingers L
    {2, 1.5, false},  // fingers R
    {0, 1.0, false},  // face
    {3, 2.0, true},   // secondary chains (hair, ears): drag and overshoot most
};

/// One attribute of the rig with its value range (per axis; rotations are axis-angle radians).
struct AttrSpec {
  std::string controller;
  std::string attribute;
  AttributeKind kind;
  Group group;
  std::array<double, 3> lo{0, 0, 0};
  std::array<double, 3> hi{0, 0, 0};
  int num_states = 0;  // discrete only
};

int param_width(AttributeKind kind) {
  return kind == AttributeKind::kScalar ? 1 : (kind == AttributeKind::kDiscrete ? 0 : 3);
}

/// The attribute table in priority order: the core body first, facial sliders last.
std::vector<std::vector<AttrSpec>> attribute_tiers() {
  using A = std::array<double, 3>;
  const auto T = AttributeKind::kTranslation;
  const auto R = AttributeKind::kRotation;
  const auto S = AttributeKind::kScale;
  const auto F = AttributeKind::kScalar;
  auto sym = [](double x, double y, double z) { return std::make_pair(A{-x, -y, -z}, A{x, y, z}); };
  std::vector<std::vector<AttrSpec>> tiers(8);
  auto add = [&](int tier, const std::string& c, const std::string& a, AttributeKind k, Group g,
                 std::pair<A, A> range) {
    tiers[tier].push_back({c, a, k, g, range.first, range.second});
  };
  auto add_lr = [&](int tier, const std::string& c, const std::string& a, AttributeKind k, Group gl,
                    Group gr, A lo, A hi, bool mirror_x) {
    tiers[tier].push_back({c + ".L", a, k, gl, lo, hi});
    A mlo = lo, mhi = hi;
    if (mirror_x) {
      mlo[0] = -hi[0];
      mhi[0] = -lo[0];
    }
    tiers[tier].push_back({c + ".R", a, k, gr, mlo, mhi});
  };
  // Tier 0, the core body (45 dims): root, hips, head, upper arms and thighs.
  add(0, "Root", "translate", T, kRoot, sym(0, 0, 0));
  add(0, "Root", "rotate", R, kRoot, sym(0, 0, 0));
  add(0, "Hips", "rotate", R, kTorso, sym(0.3, 0.3, 0.5));
  add(0, "Head", "rotate", R, kHead, sym(0.5, 0.4, 0.7));
  add_lr(0, "UpperArm", "rotate", R, kArmL, kArmR, A{-1.2, -0.8, -1.2}, A{1.2, 0.8, 1.2}, false);
  add_lr(0, "Thigh", "rotate", R, kLegL, kLegR, A{-1.0, -0.4, -0.6}, A{1.0, 0.4, 0.6}, false);
  // Tier 1: forearms, shins, spine, neck, hips translation.
  add_lr(1, "LowerArm", "rotate", R, kArmL, kArmR, A{0.0, -0.2, -0.3}, A{2.2, 0.2, 0.3}, false);
  add_lr(1, "Shin", "rotate", R, kLegL, kLegR, A{0.0, -0.1, -0.1}, A{2.0, 0.1, 0.1}, false);
  add(1, "Spine", "rotate", R, kTorso, sym(0.3, 0.25, 0.3));
  add(1, "Chest", "rotate", R, kTorso, sym(0.3, 0.25, 0.3));
  add(1, "Neck", "rotate", R, kHead, sym(0.3, 0.3, 0.3));
  add(1, "Hips", "translate", T, kTorso, std::make_pair(A{-0.05, -0.05, 0.85}, A{0.05, 0.05, 1.0}));
  // Tier 2: hands, feet, clavicles.
  add_lr(2, "Hand", "rotate", R, kHandL, kHandR, A{-0.7, -0.4, -0.7}, A{0.7, 0.4, 0.7}, false);
  add_lr(2, "Foot", "rotate", R, kLegL, kLegR, A{-0.5, -0.3, -0.3}, A{0.5, 0.3, 0.3}, false);
  add_lr(2, "Clavicle", "rotate", R, kArmL, kArmR, A{-0.25, -0.25, -0.25}, A{0.25, 0.25, 0.25},
         false);
  // Tier 3: IK targets and poles (relative to Root), toes.
  add_lr(3, "LegIK", "translate", T, kLegL, kLegR, A{0.05, -0.35, 0.0}, A{0.3, 0.35, 0.3}, true);
  add_lr(3, "LegIK", "rotate", R, kLegL, kLegR, A{-0.4, -0.3, -0.5}, A{0.4, 0.3, 0.5}, false);
  add_lr(3, "ArmIK", "translate", T, kHandL, kHandR, A{0.2, -0.5, 0.6}, A{0.7, 0.5, 1.7}, true);
  add_lr(3, "ArmIK", "rotate", R, kHandL, kHandR, A{-0.8, -0.8, -0.8}, A{0.8, 0.8, 0.8}, false);
  add_lr(3, "KneePole", "translate", T, kLegL, kLegR, A{0.05, -0.8, 0.4}, A{0.3, -0.4, 0.6}, true);
  add_lr(3, "ElbowPole", "translate", T, kArmL, kArmR, A{0.2, 0.2, 0.9}, A{0.6, 0.6, 1.3}, true);
  add_lr(3, "Toe", "rotate", R, kLegL, kLegR, A{-0.4, -0.05, -0.05}, A{0.4, 0.05, 0.05}, false);
  // Tier 4: squash and stretch.
  add(4, "Head", "scale", S, kHead, std::make_pair(A{0.9, 0.9, 0.9}, A{1.1, 1.1, 1.1}));
  add(4, "Chest", "scale", S, kTorso, std::make_pair(A{0.9, 0.9, 0.9}, A{1.1, 1.1, 1.1}));
  add(4, "Hips", "scale", S, kTorso, std::make_pair(A{0.92, 0.92, 0.92}, A{1.08, 1.08, 1.08}));
  // Tier 5: fingers (curl on x, a little spread on z).
  for (const char* finger : {"Thumb", "Index", "Middle", "Ring", "Pinky"}) {
    for (int j = 1; j <= 3; ++j) {
      add_lr(5, fmt::format("{}{}", finger, j), "rotate", R, kFingersL, kFingersR,
             A{0.0, -0.05, -0.15}, A{1.4, 0.05, 0.15}, false);
    }
  }
  // Tier 6: face controllers.
  add(6, "Jaw", "rotate", R, kFace, std::make_pair(A{0.0, -0.05, -0.1}, A{0.35, 0.05, 0.1}));
  add_lr(6, "Eye", "rotate", R, kFace, kFace, A{-0.3, 0.0, -0.4}, A{0.3, 0.0, 0.4}, false);
  for (const char* c : {"Brow", "BrowInner", "MouthCorner", "Cheek"}) {
    add_lr(6, c, "translate", T, kFace, kFace, A{-0.015, -0.015, -0.015}, A{0.015, 0.015, 0.015},
           false);
  }
  add(6, "LipUpper", "translate", T, kFace, sym(0.01, 0.01, 0.01));
  add(6, "LipLower", "translate", T, kFace, sym(0.01, 0.01, 0.01));
  add_lr(6, "Lid", "blink", F, kFace, kFace, A{0, 0, 0}, A{1, 0, 0}, false);
  // Tier 7: secondary chains for follow-through.
  for (int j = 1; j <= 6; ++j) {
    add(7, fmt::format("Hair{}", j), "rotate", R, kSecondary, sym(0.3, 0.3, 0.3));
  }
  add_lr(7, "Ear", "rotate", R, kSecondary, kSecondary, A{-0.3, -0.3, -0.3}, A{0.3, 0.3, 0.3},
         false);
  return tiers;
}

/// Blender data path of an attribute.
std::string data_path(const AttrSpec& a) {
  switch (a.kind) {
    case AttributeKind::kTranslation:
      return rig::curve_data_path(a.controller, "location");
    case AttributeKind::kRotation:
      return rig::curve_data_path(a.controller, "rotation_quaternion");
    case AttributeKind::kScale:
      return rig::curve_data_path(a.controller, "scale");
    default:
      return rig::curve_data_path(a.controller, a.attribute, true);
  }
}

int curve_count(AttributeKind kind) {
  switch (kind) {
    case AttributeKind::kRotation:
      return 4;  // w, x, y, z
    case AttributeKind::kTranslation:
    case AttributeKind::kScale:
      return 3;
    default:
      return 1;
  }
}

/// Unit quaternion (w, x, y, z) of an axis-angle vector.
std::array<double, 4> axis_angle_quat(const double* v) {
  const double angle = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
  if (angle < 1e-12) return {1, 0, 0, 0};
  const double s = std::sin(0.5 * angle) / angle;
  return {std::cos(0.5 * angle), v[0] * s, v[1] * s, v[2] * s};
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// The character

struct SyntheticCharacter::Impl {
  SyntheticOptions options;
  rig::RigSchema schema;
  int root_controller = -1;
  std::vector<AttrSpec> attrs;    // continuous attributes, then discrete ones, in curve order
  std::vector<int> param_offset;  // per attribute: first parameter
  int num_params = 0;
  std::vector<std::vector<double>> library;  // [library_size][num_params]
  std::vector<double> half_range;            // per parameter
  std::vector<Group> param_group;            // per parameter
  std::vector<char> param_slider;            // per parameter: a facial slider (scalar)

  explicit Impl(SyntheticOptions o) : options(std::move(o)) {
    options.validate();
    build_rig();
    build_library();
  }

  void build_rig() {
    std::vector<AttrSpec> chosen;
    int used = 0;
    const int budget = options.pose_dim;
    for (const auto& tier : attribute_tiers()) {
      for (const auto& a : tier) {
        const int width = rig::attribute_width(a.kind);
        if (used + width <= budget) {
          chosen.push_back(a);
          used += width;
        }
      }
    }
    // Facial sliders fill the rest, so D is exact.
    for (int i = 0; used < budget; ++i, ++used) {
      chosen.push_back({"Face",
                        fmt::format("shape_{:03d}", i),
                        AttributeKind::kScalar,
                        kFace,
                        {0, 0, 0},
                        {1, 0, 0}});
    }
    // Discrete attributes: FK/IK switches on the IK controllers, the mouth selector.
    for (const char* side : {".L", ".R"}) {
      chosen.push_back({std::string("ArmIK") + side,
                        "ik_fk",
                        AttributeKind::kDiscrete,
                        side[1] == 'L' ? kHandL : kHandR,
                        {},
                        {},
                        2});
      chosen.push_back({std::string("LegIK") + side,
                        "ik_fk",
                        AttributeKind::kDiscrete,
                        side[1] == 'L' ? kLegL : kLegR,
                        {},
                        {},
                        2});
    }
    chosen.push_back({"Face", "mouth_shape", AttributeKind::kDiscrete, kFace, {}, {}, 8});

    // Lay the rig out as rig::clip_from_curves lays out curve files.
    std::map<std::string, std::vector<rig::Attribute>> controllers;
    for (const auto& a : chosen)
      controllers[a.controller].push_back({a.attribute, a.kind, a.num_states});
    rig::RigSchema unsorted;
    for (auto& [name, list] : controllers) unsorted.add_controller({name, list});
    schema = rig::union_schema({unsorted});
    root_controller = schema.find_controller("Root");

    // Attributes in schema order: continuous by slice, then discrete.
    auto spec_of = [&](const std::string& c, const std::string& a) -> const AttrSpec& {
      for (const auto& s : chosen) {
        if (s.controller == c && s.attribute == a) return s;
      }
      throw std::logic_error("synthetic rig: missing spec " + c + "." + a);
    };
    for (const auto& s : schema.slices()) {
      const auto& ctrl = schema.controllers()[s.controller];
      attrs.push_back(spec_of(ctrl.name, ctrl.attributes[s.attribute].name));
    }
    for (const auto& d : schema.discrete_slots()) {
      const auto& ctrl = schema.controllers()[d.controller];
      attrs.push_back(spec_of(ctrl.name, ctrl.attributes[d.attribute].name));
    }
    for (const auto& a : attrs) {
      param_offset.push_back(num_params);
      const int w = param_width(a.kind);
      for (int i = 0; i < w; ++i) {
        half_range.push_back(0.5 * (a.hi[i] - a.lo[i]));
        param_group.push_back(a.group);
        param_slider.push_back(a.kind == AttributeKind::kScalar && a.group == kFace);
      }
      num_params += w;
    }
  }

  void build_library() {
    Rng rng(schedules::derive_seed(options.character_seed, 0x11b7a7));
    library.assign(options.library_size, std::vector<double>(num_params, 0.0));
    for (auto& pose : library) {
      for (size_t a = 0; a < attrs.size(); ++a) {
        const int w = param_width(attrs[a].kind);
        for (int i = 0; i < w; ++i) {
          pose[param_offset[a] + i] = schedules::uniform(rng, attrs[a].lo[i], attrs[a].hi[i]);
        }
      }
    }
  }

  SyntheticClip generate(const std::string& name, uint64_t seed, int64_t target_frames) const;
};

namespace {

/// One key of the blocking + in-betweening plan: a full pose at a frame.
struct PlanKey {
  int64_t frame = 0;
  std::vector<double> params;
  std::vector<int> discrete;
  bool block = false;
  int move = 0;  ///< the move the key belongs to (a hold's end belongs to the move that arrived)
};

struct Planner {
  const SyntheticCharacter::Impl& c;
  const SyntheticStyle& s;
  Rng& rng;
  int library_index = -1;
  double root_yaw = 0;

  int64_t block_gap() {
    if (schedules::bernoulli(rng, s.long_gap_prob)) {
      const double extra = -s.long_gap_mean * std::log(1.0 - schedules::uniform01(rng));
      return std::min<int64_t>(s.gap_limit, s.gap_max + 1 + static_cast<int64_t>(extra));
    }
    return schedules::uniform_int(rng, s.gap_min, s.gap_max);
  }

  bool is_root_param(int p) const { return c.param_group[p] == kRoot; }

  std::vector<double> library_pose() {
    int index = library_index;
    while (index == library_index) {
      index = static_cast<int>(schedules::uniform_int(rng, 0, c.options.library_size - 1));
    }
    library_index = index;
    std::vector<double> pose = c.library[index];
    for (int p = 0; p < c.num_params; ++p) {
      pose[p] += schedules::normal(rng, 0.0, s.pose_variation * c.half_range[p]);
    }
    return pose;
  }

  void set_root(std::vector<double>& pose, const double* translation, double yaw) const {
    for (size_t a = 0; a < c.attrs.size(); ++a) {
      if (c.attrs[a].group != kRoot) continue;
      const int o = c.param_offset[a];
      if (c.attrs[a].kind == AttributeKind::kTranslation) {
        for (int i = 0; i < 3; ++i) pose[o + i] = translation[i];
      } else if (c.attrs[a].kind == AttributeKind::kRotation) {
        pose[o] = 0;
        pose[o + 1] = 0;
        pose[o + 2] = yaw;
      }
    }
  }

  void root_translation(const std::vector<double>& pose, double* out) const {
    out[0] = out[1] = out[2] = 0;
    for (size_t a = 0; a < c.attrs.size(); ++a) {
      if (c.attrs[a].group == kRoot && c.attrs[a].kind == AttributeKind::kTranslation) {
        for (int i = 0; i < 3; ++i) out[i] = pose[c.param_offset[a] + i];
      }
    }
  }

  std::vector<double> first_pose() {
    std::vector<double> pose = library_pose();
    root_yaw = schedules::uniform(rng, -M_PI, M_PI);
    const double zero[3] = {0, 0, 0};
    set_root(pose, zero, root_yaw);
    return pose;
  }

  /// The next block pose: a new library pose for the parts that move, the rest kept.
  std::vector<double> next_pose(const std::vector<double>& current) {
    const std::vector<double> target = library_pose();
    std::array<bool, kGroupCount> moves{};
    const bool partial = schedules::bernoulli(rng, s.partial_move_prob);
    bool any = false;
    for (int g = 0; g < kGroupCount; ++g) {
      if (!kGroupInfo[g].body) continue;
      moves[g] = !partial || schedules::bernoulli(rng, 0.35);
      any = any || moves[g];
    }
    if (!any) moves[kArmL + static_cast<int>(schedules::uniform_int(rng, 0, 1))] = true;
    moves[kFingersL] = schedules::bernoulli(rng, s.finger_change_prob);
    moves[kFingersR] = schedules::bernoulli(rng, s.finger_change_prob);
    moves[kFace] = schedules::bernoulli(rng, s.face_change_prob);
    std::vector<double> pose = current;
    for (int p = 0; p < c.num_params; ++p) {
      // Facial sliders are keyed sparsely: each takes part in a face change with probability
      // slider_change_prob.
      if (moves[c.param_group[p]] &&
          (!c.param_slider[p] || schedules::bernoulli(rng, s.slider_change_prob))) {
        pose[p] = target[p];
      }
    }
    double t[3];
    root_translation(current, t);
    if (schedules::bernoulli(rng, s.travel_prob)) {
      const double dir = schedules::uniform(rng, -M_PI, M_PI);
      const double dist = schedules::uniform(rng, 0.2, 1.2);
      t[0] += dist * std::cos(dir);
      t[1] += dist * std::sin(dir);
    }
    if (schedules::bernoulli(rng, s.turn_prob)) root_yaw += schedules::normal(rng, 0.0, 0.7);
    set_root(pose, t, root_yaw);
    return pose;
  }

  /// Moving hold: the body drifts a little, the root, fingers and face stay.
  std::vector<double> drift(const std::vector<double>& pose) {
    std::vector<double> out = pose;
    for (int p = 0; p < c.num_params; ++p) {
      if (kGroupInfo[c.param_group[p]].body) {
        out[p] += schedules::normal(rng, 0.0, s.hold_drift * c.half_range[p]);
      }
    }
    return out;
  }

  /// RMS of the body's move in half-ranges.
  double move_size(const std::vector<double>& a, const std::vector<double>& b) const {
    double total = 0;
    int count = 0;
    for (int p = 0; p < c.num_params; ++p) {
      if (!kGroupInfo[c.param_group[p]].body || c.half_range[p] <= 0) continue;
      const double d = (b[p] - a[p]) / c.half_range[p];
      total += d * d;
      ++count;
    }
    return count ? std::sqrt(total / count) : 0.0;
  }

  /// a + amount * gain(part) * (b - a), per parameter.
  std::vector<double> extrapolate(const std::vector<double>& a, const std::vector<double>& b,
                                  double amount) const {
    std::vector<double> out(a.size());
    for (int p = 0; p < c.num_params; ++p) {
      out[p] = a[p] + amount * kGroupInfo[c.param_group[p]].gain * (b[p] - a[p]);
    }
    return out;
  }

  /// In-between keys of the move from (ta, A) to (tb, B): anticipation, breakdown, overshoot.
  std::vector<PlanKey> transition(int64_t ta, const std::vector<double>& a, int64_t tb,
                                  const std::vector<double>& b, const std::vector<int>& discrete) {
    std::vector<PlanKey> keys;
    const bool large = move_size(a, b) >= s.large_move;
    int64_t t_end = tb;
    std::vector<double> end_pose = b;
    PlanKey over;
    bool has_over = false;
    if (large && tb - ta >= s.settle_min + 3 && schedules::bernoulli(rng, s.overshoot_prob)) {
      const int64_t settle =
          schedules::uniform_int(rng, s.settle_min, std::min(s.settle_max, tb - ta - 3));
      // Past the target: B + overshoot (B - A).
      std::vector<double> o = extrapolate(b, a, -s.overshoot);
      over = {tb - settle, o, discrete, false};
      has_over = true;
      t_end = tb - settle;
      end_pose = o;
    }
    int64_t t_start = ta;
    std::vector<double> start_pose = a;
    if (large && t_end - ta >= 4 && schedules::bernoulli(rng, s.anticipation_prob)) {
      const int64_t lead = std::clamp<int64_t>(std::llround(0.25 * (t_end - ta)), 1, 3);
      std::vector<double> ant = extrapolate(a, b, -s.anticipation);  // A - anticipation (B - A)
      keys.push_back({ta + lead, ant, discrete, false});
      t_start = ta + lead;
      start_pose = ant;
    }
    if (t_end - t_start >= s.breakdown_min_gap && schedules::bernoulli(rng, s.breakdown_prob)) {
      const double w = schedules::uniform(rng, 0.35, 0.65);
      const int64_t t = std::clamp<int64_t>(t_start + std::llround(w * (t_end - t_start)),
                                            t_start + 1, t_end - 1);
      std::vector<double> bd(a.size());
      for (int p = 0; p < c.num_params; ++p) {
        const double d = end_pose[p] - start_pose[p];
        bd[p] = start_pose[p] + w * d;
        if (!is_root_param(p)) bd[p] += s.breakdown_arc * std::abs(d) * schedules::normal(rng);
      }
      keys.push_back({t, bd, discrete, false});
    }
    if (has_over) keys.push_back(over);
    return keys;
  }
};

/// A curve key before handles: frame, value, interpolation, and whether it is a block key.
struct RawKey {
  double frame;
  double value;
  io::KeyInterpolation interpolation;
  bool block;
};

/// Handles: block keys are flat with eased handles (slow in / slow out); in-between keys are
/// auto-clamped (slope of the neighbours' secant, flat at extremes) with handles at 1/3.
io::FCurve make_curve(const std::string& path, int index, const std::string& group,
                      const std::vector<RawKey>& raw, double block_handle) {
  io::FCurve curve;
  curve.data_path = path;
  curve.array_index = index;
  curve.group = group;
  curve.extrapolation = io::CurveExtrapolation::kConstant;
  const size_t n = raw.size();
  curve.keys.resize(n);
  for (size_t i = 0; i < n; ++i) {
    const RawKey& k = raw[i];
    double slope = 0;
    if (!k.block && i > 0 && i + 1 < n) {
      const double vp = raw[i - 1].value;
      const double vn = raw[i + 1].value;
      if ((k.value > vp && k.value < vn) || (k.value < vp && k.value > vn)) {
        slope = (vn - vp) / (raw[i + 1].frame - raw[i - 1].frame);
      }
    }
    const double lambda = k.block ? block_handle : 1.0 / 3.0;
    const double left = i > 0 ? k.frame - raw[i - 1].frame : (n > 1 ? raw[1].frame - k.frame : 1.0);
    const double right = i + 1 < n ? raw[i + 1].frame - k.frame : left;
    io::CurveKey& key = curve.keys[i];
    key.frame = k.frame;
    key.value = k.value;
    key.interpolation = k.interpolation;
    key.handle_left = {k.frame - lambda * left, k.value - slope * lambda * left};
    key.handle_right = {k.frame + lambda * right, k.value + slope * lambda * right};
    const bool vector = k.interpolation == io::KeyInterpolation::kLinear;
    key.handle_left_type = key.handle_right_type =
        vector ? "VECTOR" : (k.block ? "ALIGNED" : "AUTO_CLAMPED");
    key.easing = "AUTO";
  }
  return curve;
}

}  // namespace

SyntheticClip SyntheticCharacter::Impl::generate(const std::string& name, uint64_t seed,
                                                 int64_t target_frames) const {
  const SyntheticStyle& s = options.style;
  Rng rng(seed);
  if (target_frames <= 0) {
    target_frames = schedules::uniform_int(rng, options.min_frames, options.max_frames);
  }
  Planner planner{*this, s, rng};
  const int num_discrete = schema.discrete_dim();
  const size_t num_continuous = attrs.size() - static_cast<size_t>(num_discrete);

  // --- blocking and in-betweening plan (full poses at frames) ---
  std::vector<PlanKey> plan;
  std::vector<double> pose = planner.first_pose();
  std::vector<int> discrete(num_discrete, 0);
  for (int d = 0; d < num_discrete; ++d) {
    const auto& a = attrs[num_continuous + d];
    discrete[d] = static_cast<int>(schedules::uniform_int(rng, 0, a.num_states - 1));
  }
  plan.push_back({0, pose, discrete, true, 0});
  int64_t t = 0;
  int move = 0;
  while (t < target_frames - 1) {
    if (schedules::bernoulli(rng, s.hold_prob)) {
      const int64_t hold = std::max<int64_t>(2, std::llround(planner.block_gap() * s.hold_scale));
      pose = planner.drift(pose);
      t += hold;
      plan.push_back({t, pose, discrete, true, move});
      if (t >= target_frames - 1) break;
    }
    const int64_t gap = planner.block_gap();
    std::vector<double> next = planner.next_pose(pose);
    ++move;
    auto inbetweens = planner.transition(t, pose, t + gap, next, discrete);
    for (auto& k : inbetweens) k.move = move;
    plan.insert(plan.end(), inbetweens.begin(), inbetweens.end());
    for (int d = 0; d < num_discrete; ++d) {
      const auto& a = attrs[num_continuous + d];
      const double p = a.group == kFace ? s.face_switch_prob : s.ik_switch_prob;
      if (schedules::bernoulli(rng, p)) {
        discrete[d] =
            (discrete[d] + 1 + static_cast<int>(schedules::uniform_int(rng, 0, a.num_states - 2))) %
            a.num_states;
      }
    }
    t += gap;
    pose = std::move(next);
    plan.push_back({t, pose, discrete, true, move});
  }
  const int64_t num_frames = t + 1;

  // Overlapping action: per part and move, a delay of base x overlap x U(0.5, 1.5) frames,
  // rounded up with the probability of its fraction (so small overlaps still show).
  std::vector<std::array<int64_t, kGroupCount>> delays(move + 1);
  for (auto& per_move : delays) {
    for (int g = 0; g < kGroupCount; ++g) {
      const double d = kGroupInfo[g].delay * s.overlap * schedules::uniform(rng, 0.5, 1.5);
      const double whole = std::floor(d);
      per_move[g] = static_cast<int64_t>(whole) + (schedules::bernoulli(rng, d - whole) ? 1 : 0);
    }
  }

  SyntheticClip out;
  for (const auto& k : plan) (k.block ? out.block_keys : out.breakdown_keys).push_back(k.frame);

  // --- curves: one attribute at a time ---
  const double block_handle = 1.0 / 3.0 + s.snappiness * (0.5 - 1.0 / 3.0);
  io::CurveClip curves;
  curves.name = name;
  curves.fps = options.fps;
  curves.frame_start = 0;
  curves.frame_end = static_cast<int>(num_frames - 1);
  std::vector<io::FCurve> discrete_curves;
  for (size_t a = 0; a < attrs.size(); ++a) {
    const AttrSpec& spec = attrs[a];
    const bool is_discrete = spec.kind == AttributeKind::kDiscrete;
    const int ncurves = curve_count(spec.kind);
    // Interpolation family of this attribute in this clip.
    io::KeyInterpolation family = io::KeyInterpolation::kBezier;
    const double u = schedules::uniform01(rng);
    if (is_discrete || u < s.constant_curve_prob) {
      family = io::KeyInterpolation::kConstant;
    } else if (u < s.constant_curve_prob + s.linear_curve_prob) {
      family = io::KeyInterpolation::kLinear;
    }
    // Key times of this part: delayed by its overlap (the first and last frame stay).
    std::vector<int64_t> frames;
    std::vector<const PlanKey*> sources;
    for (size_t i = 0; i < plan.size(); ++i) {
      if (is_discrete && !plan[i].block) continue;
      const bool last = i + 1 == plan.size();
      int64_t f = plan[i].frame;
      if (i > 0 && !is_discrete) f += delays[plan[i].move][spec.group];
      if (last) {
        f = num_frames - 1;
        while (!frames.empty() && frames.back() >= f) {
          frames.pop_back();
          sources.pop_back();
        }
      } else {
        // A shorter delay after a longer one: keep the keys in order.
        if (!frames.empty() && f <= frames.back()) f = frames.back() + 1;
        if (f >= num_frames - 1) continue;  // pushed past the end: the final pose wins
      }
      frames.push_back(f);
      sources.push_back(&plan[i]);
    }
    // Values per key and curve; rotations as sign-continuous quaternions.
    std::vector<std::array<double, 4>> values(frames.size());
    for (size_t i = 0; i < frames.size(); ++i) {
      const PlanKey& k = *sources[i];
      if (is_discrete) {
        values[i] = {static_cast<double>(k.discrete[a - num_continuous]), 0, 0, 0};
      } else if (spec.kind == AttributeKind::kRotation) {
        values[i] = axis_angle_quat(&k.params[param_offset[a]]);
        if (i > 0) {
          const auto& q = values[i - 1];
          const double dot =
              q[0] * values[i][0] + q[1] * values[i][1] + q[2] * values[i][2] + q[3] * values[i][3];
          if (dot < 0) {
            for (auto& v : values[i]) v = -v;
          }
        }
      } else {
        for (int j = 0; j < param_width(spec.kind); ++j)
          values[i][j] = k.params[param_offset[a] + j];
      }
    }
    // Runs of identical keys keep only their ends (the curve is flat in between either way). The
    // Root keeps every key, as animators key the main controller on every pose: so every planned
    // frame (block or in-between) carries a key.
    std::vector<size_t> keep;
    for (size_t i = 0; i < frames.size(); ++i) {
      const bool same_prev = i > 0 && values[i] == values[i - 1];
      const bool same_next = i + 1 < frames.size() && values[i] == values[i + 1];
      if (spec.group == kRoot || !(same_prev && same_next)) keep.push_back(i);
    }
    std::vector<io::KeyInterpolation> interp(keep.size(), family);
    if (family == io::KeyInterpolation::kBezier) {
      for (auto& m : interp) {
        if (schedules::bernoulli(rng, s.linear_key_prob)) m = io::KeyInterpolation::kLinear;
      }
    }
    for (int j = 0; j < ncurves; ++j) {
      std::vector<RawKey> raw;
      raw.reserve(keep.size());
      for (size_t r = 0; r < keep.size(); ++r) {
        const size_t i = keep[r];
        raw.push_back({static_cast<double>(frames[i]), values[i][j], interp[r], sources[i]->block});
      }
      io::FCurve curve = make_curve(data_path(spec), j, spec.controller, raw, block_handle);
      (is_discrete ? discrete_curves : curves.curves).push_back(std::move(curve));
    }
  }

  // --- the dense sequence: the evaluation of the curves ---
  out.clip = rig::clip_from_curves(curves, &schema);
  out.clip.discrete = torch::zeros({num_frames, num_discrete}, torch::kLong);
  auto dacc = out.clip.discrete.accessor<int64_t, 2>();
  for (int d = 0; d < num_discrete; ++d) {
    for (int64_t f = 0; f < num_frames; ++f) {
      dacc[f][d] = std::llround(discrete_curves[d].evaluate(static_cast<double>(f)));
    }
  }
  curves.curves.insert(curves.curves.end(), std::make_move_iterator(discrete_curves.begin()),
                       std::make_move_iterator(discrete_curves.end()));
  curves.key_frames = io::curve_key_frames(curves.curves, curves.frame_start);
  out.clip.name = name;
  out.clip.production_keys = out.block_keys;
  out.clip.root_controller = root_controller;
  out.all_keys.assign(curves.key_frames.begin(), curves.key_frames.end());
  out.curves = std::move(curves);
  return out;
}

SyntheticCharacter::SyntheticCharacter(SyntheticOptions options)
    : impl_(std::make_shared<const Impl>(std::move(options))) {}

const SyntheticOptions& SyntheticCharacter::options() const { return impl_->options; }
const rig::RigSchema& SyntheticCharacter::schema() const { return impl_->schema; }
int SyntheticCharacter::root_controller() const { return impl_->root_controller; }

SyntheticClip SyntheticCharacter::generate_clip(const std::string& name, uint64_t seed,
                                                int64_t target_frames) const {
  return impl_->generate(name, seed, target_frames);
}

std::vector<SyntheticClip> SyntheticCharacter::generate(double hours, uint64_t seed,
                                                        int num_threads) const {
  if (!(hours > 0)) {
    throw core::Error(core::ErrorClass::kConfig, fmt::format("hours must be > 0 (got {})", hours));
  }
  const auto& o = impl_->options;
  const double total = hours * 3600.0 * o.fps;
  Rng rng(seed);
  std::vector<int64_t> lengths;
  double sum = 0;
  while (sum < total) {
    lengths.push_back(schedules::uniform_int(rng, o.min_frames, o.max_frames));
    sum += static_cast<double>(lengths.back());
  }
  std::vector<SyntheticClip> clips(lengths.size());
  core::parallel_for(clips.size(), num_threads, [&](size_t i) {
    clips[i] = impl_->generate(fmt::format("{}_{:05d}", o.name_prefix, i),
                               schedules::derive_seed(seed, i), lengths[i]);
  });
  return clips;
}

rig::Clip synthetic_clip_from_curves(const io::CurveClip& curves, const rig::RigSchema& schema) {
  // rig::clip_from_curves carries discrete custom properties and finds "Root" itself.
  return rig::clip_from_curves(curves, &schema);
}

}  // namespace aislib::data
