#include "aislib/rig/clip.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <fstream>
#include <map>
#include <regex>
#include <set>

#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include "aislib/core/error.h"
#include "aislib/geometry/kinematics.h"
#include "aislib/rig/curve_paths.h"

namespace aislib::rig {
namespace {

constexpr double kPi = 3.14159265358979323846;

bool is_position(io::BvhChannel c) {
  return c == io::BvhChannel::kXposition || c == io::BvhChannel::kYposition ||
         c == io::BvhChannel::kZposition;
}
int axis_of(io::BvhChannel c) {
  switch (c) {
    case io::BvhChannel::kXposition:
    case io::BvhChannel::kXrotation: return 0;
    case io::BvhChannel::kYposition:
    case io::BvhChannel::kYrotation: return 1;
    default: return 2;
  }
}

/// Per joint: the column of each position axis and of each rotation channel (in channel order).
struct JointChannels {
  std::array<int, 3> position{-1, -1, -1};
  std::vector<int> rotation_columns;
  std::string rotation_order;  // e.g. "ZYX"
};

std::vector<JointChannels> channel_layout(const io::BvhClip& bvh) {
  std::vector<JointChannels> out(bvh.joints.size());
  for (size_t j = 0; j < bvh.joints.size(); ++j) {
    const int base = bvh.channel_offset(static_cast<int>(j));
    const auto& chans = bvh.joints[j].channels;
    for (size_t c = 0; c < chans.size(); ++c) {
      if (is_position(chans[c])) {
        out[j].position[axis_of(chans[c])] = base + static_cast<int>(c);
      } else {
        out[j].rotation_columns.push_back(base + static_cast<int>(c));
        out[j].rotation_order += "XYZ"[axis_of(chans[c])];
      }
    }
  }
  return out;
}

bool has_position(const JointChannels& jc) { return jc.position[0] >= 0 || jc.position[1] >= 0 || jc.position[2] >= 0; }

/// Completes a partial rotation order ("Z", "ZY") to three axes so that missing axes get angle 0.
std::string complete_order(const std::string& order) {
  std::string out = order;
  for (char a : std::string("XYZ")) {
    if (out.find(a) == std::string::npos) out += a;
  }
  return out;
}

void check_finite(const torch::Tensor& t, const std::string& what) {
  if (!torch::isfinite(t).all().item<bool>()) throw core::DataError(what + " holds NaN or Inf values");
}

}  // namespace

Clip clip_from_bvh(const io::BvhClip& bvh, const std::string& source) {
  const std::string where = source.empty() ? bvh.name : source;
  if (bvh.num_frames <= 0) throw core::DataError(where + ": clip has no frames");
  const int C = bvh.num_channels();
  const int64_t N = bvh.num_frames;
  auto motion = torch::from_blob(const_cast<double*>(bvh.motion.data()), {N, C}, torch::kDouble).clone();
  check_finite(motion, where);
  const auto layout = channel_layout(bvh);

  Clip clip;
  clip.name = bvh.name;
  clip.source = source;
  // BVH stores a rounded frame time (0.033333): snap the rate to the integer it stands for.
  clip.fps = bvh.fps();
  if (std::abs(clip.fps - std::round(clip.fps)) < 0.01) clip.fps = std::round(clip.fps);
  Skeleton sk;
  sk.header = bvh;
  sk.header.motion.clear();
  sk.header.num_frames = 0;
  std::vector<double> offsets;
  std::vector<torch::Tensor> parts;
  int first_position_joint = -1, moving_position_joint = -1;
  for (size_t j = 0; j < bvh.joints.size(); ++j) {
    const auto& joint = bvh.joints[j];
    const auto& jc = layout[j];
    sk.joint_names.push_back(joint.name);
    sk.parents.push_back(joint.parent);
    offsets.insert(offsets.end(), joint.offset.begin(), joint.offset.end());
    sk.orders.push_back(geometry::parse_euler_order(complete_order(jc.rotation_order)));
    Controller ctrl{joint.name, {}};
    if (has_position(jc)) {
      ctrl.attributes.push_back({"translate", AttributeKind::kTranslation});
      std::vector<torch::Tensor> axes;
      for (int a = 0; a < 3; ++a) {
        axes.push_back(jc.position[a] >= 0 ? motion.select(1, jc.position[a])
                                           : torch::full({N}, joint.offset[a], torch::kDouble));
      }
      auto translate = torch::stack(axes, 1);
      parts.push_back(translate);
      if (first_position_joint < 0) first_position_joint = static_cast<int>(j);
      if (moving_position_joint < 0 && (translate - translate[0]).abs().max().item<double>() > 0) {
        moving_position_joint = static_cast<int>(j);
      }
    }
    if (!jc.rotation_columns.empty()) {
      ctrl.attributes.push_back({"rotate", AttributeKind::kRotation});
      auto angles = torch::zeros({N, 3}, torch::kDouble);
      for (size_t k = 0; k < jc.rotation_columns.size(); ++k) {
        angles.select(1, static_cast<int64_t>(k)).copy_(motion.select(1, jc.rotation_columns[k]));
      }
      angles = angles * (kPi / 180.0);
      parts.push_back(geometry::matrix_to_sixd(geometry::euler_to_matrix(angles, sk.orders.back())));
    }
    if (!ctrl.attributes.empty()) clip.schema.add_controller(std::move(ctrl));
  }
  const int J = static_cast<int>(bvh.joints.size());
  sk.offsets = torch::tensor(offsets, torch::kDouble).view({J, 3});
  // The root is the first joint whose position channels move (Bandai-Namco's joint_Root is
  // all zero and its Hips carry the motion); else the first joint with position channels.
  sk.root_joint = moving_position_joint >= 0 ? moving_position_joint : std::max(first_position_joint, 0);
  if (first_position_joint >= 0) clip.root_controller = clip.schema.find_controller(bvh.joints[sk.root_joint].name);
  clip.pose = parts.empty() ? torch::zeros({N, 0}) : torch::cat(parts, 1).to(torch::kFloat);
  clip.discrete = torch::zeros({N, 0}, torch::kLong);
  clip.skeleton = std::move(sk);
  return clip;
}

namespace {

/// Unwraps Euler angles (degrees) over time: each frame picks, among the two equivalent Euler
/// solutions shifted by multiples of 360°, the one closest to the previous frame.
void make_euler_continuous(double* angles, int64_t frames, int64_t stride) {
  auto wrap_near = [](double a, double ref) { return a + 360.0 * std::round((ref - a) / 360.0); };
  for (int64_t t = 1; t < frames; ++t) {
    const double* prev = angles + (t - 1) * stride;
    double* cur = angles + t * stride;
    double a[3], b[3];
    for (int k = 0; k < 3; ++k) a[k] = wrap_near(cur[k], prev[k]);
    // The other solution of an intrinsic Euler triple: (a0+180, 180-a1, a2+180).
    b[0] = wrap_near(cur[0] + 180.0, prev[0]);
    b[1] = wrap_near(180.0 - cur[1], prev[1]);
    b[2] = wrap_near(cur[2] + 180.0, prev[2]);
    double da = 0, db = 0;
    for (int k = 0; k < 3; ++k) {
      da += std::abs(a[k] - prev[k]);
      db += std::abs(b[k] - prev[k]);
    }
    const double* best = db < da ? b : a;
    for (int k = 0; k < 3; ++k) cur[k] = best[k];
  }
}

}  // namespace

io::BvhClip clip_to_bvh(const Clip& clip) {
  if (!clip.skeleton) throw core::DataError(clip.name + ": clip has no skeleton to write as BVH");
  const auto& sk = *clip.skeleton;
  io::BvhClip out = sk.header;
  out.name = clip.name;
  out.frame_time = 1.0 / clip.fps;
  const int64_t N = clip.num_frames();
  out.num_frames = static_cast<int>(N);
  const int C = out.num_channels();
  auto motion = torch::zeros({N, C}, torch::kDouble);
  const auto layout = channel_layout(out);
  auto pose = clip.pose.to(torch::kDouble);
  for (size_t j = 0; j < out.joints.size(); ++j) {
    const auto& jc = layout[j];
    const int ci = clip.schema.find_controller(out.joints[j].name);
    if (ci < 0) continue;
    const auto& ctrl = clip.schema.controllers()[ci];
    for (const auto& attr : ctrl.attributes) {
      const auto& s = clip.schema.slice(ctrl.name, attr.name);
      auto values = pose.narrow(1, s.offset, s.width);
      if (attr.kind == AttributeKind::kTranslation) {
        for (int a = 0; a < 3; ++a) {
          if (jc.position[a] >= 0) motion.select(1, jc.position[a]).copy_(values.select(1, a));
        }
      } else if (attr.kind == AttributeKind::kRotation) {
        auto angles = geometry::matrix_to_euler(geometry::sixd_to_matrix(values), sk.orders[j]) * (180.0 / kPi);
        angles = angles.contiguous();
        make_euler_continuous(angles.data_ptr<double>(), N, 3);
        for (size_t k = 0; k < jc.rotation_columns.size(); ++k) {
          motion.select(1, jc.rotation_columns[k]).copy_(angles.select(1, static_cast<int64_t>(k)));
        }
      }
    }
  }
  motion = motion.contiguous();
  out.motion.assign(motion.data_ptr<double>(), motion.data_ptr<double>() + N * C);
  return out;
}

torch::Tensor joint_positions(const Clip& clip) {
  if (!clip.skeleton) throw core::DataError(clip.name + ": clip has no skeleton for forward kinematics");
  const auto& sk = *clip.skeleton;
  const int64_t N = clip.num_frames();
  const int64_t J = static_cast<int64_t>(sk.joint_names.size());
  auto pose = clip.pose.to(torch::kDouble);
  auto rotations = torch::zeros({N, J, 4}, torch::kDouble);
  rotations.select(2, 0).fill_(1.0);
  auto offsets = sk.offsets.unsqueeze(0).repeat({N, 1, 1});
  for (int64_t j = 0; j < J; ++j) {
    const int ci = clip.schema.find_controller(sk.joint_names[j]);
    if (ci < 0) continue;
    for (const auto& attr : clip.schema.controllers()[ci].attributes) {
      const auto& s = clip.schema.slice(sk.joint_names[j], attr.name);
      auto values = pose.narrow(1, s.offset, s.width);
      if (attr.kind == AttributeKind::kRotation) {
        rotations.select(1, j).copy_(geometry::sixd_to_quat(values));
      } else if (attr.kind == AttributeKind::kTranslation) {
        offsets.select(1, j).copy_(values);  // position channels replace the OFFSET
      }
    }
  }
  auto root = offsets.select(1, 0).clone();
  return geometry::forward_kinematics(rotations, offsets, root, sk.parents).global_positions;
}

// ---------------------------------------------------------------------------------------------
// Curves

namespace {

struct CurveTarget {
  std::string controller;  // the bone, or kObjectController
  std::string property;    // location | rotation_quaternion | rotation_euler | scale | custom name
  bool custom = false;
};

bool is_transform_property(const std::string& p) {
  return p == "location" || p == "rotation_quaternion" || p == "rotation_euler" || p == "scale";
}

CurveTarget parse_data_path(const std::string& path, const std::string& source) {
  static const std::regex bone_re(R"re(^pose\.bones\["([^"]+)"\]\.(\w+)$)re");
  static const std::regex custom_re(R"re(^pose\.bones\["([^"]+)"\]\["([^"]+)"\]$)re");
  static const std::regex object_custom_re(R"re(^\["([^"]+)"\]$)re");
  std::smatch m;
  if (std::regex_match(path, m, bone_re)) return {m[1], m[2], false};
  if (std::regex_match(path, m, custom_re)) return {m[1], m[2], true};
  // The armature object itself.
  if (is_transform_property(path)) return {kObjectController, path, false};
  if (std::regex_match(path, m, object_custom_re)) return {kObjectController, m[1], true};
  throw core::DataError(
      source + ": unsupported curve data_path '" + path +
      "' (expected location|rotation_quaternion|rotation_euler|scale or "
      "[\"PROP\"] on the armature object, pose.bones[\"NAME\"].location|"
      "rotation_quaternion|rotation_euler|scale or pose.bones[\"NAME\"][\"PROP\"])");
}

/// The attribute a curve property maps to.
Attribute attribute_for(const CurveTarget& t) {
  if (t.custom) return {t.property, AttributeKind::kScalar};
  if (t.property == "location") return {"translate", AttributeKind::kTranslation};
  if (t.property == "rotation_quaternion" || t.property == "rotation_euler") return {"rotate", AttributeKind::kRotation};
  if (t.property == "scale") return {"scale", AttributeKind::kScale};
  throw core::DataError("unsupported curve property '" + t.property + "' on bone '" + t.controller +
                        "'");
}

int attribute_rank(AttributeKind k) {
  switch (k) {
    case AttributeKind::kTranslation: return 0;
    case AttributeKind::kRotation: return 1;
    case AttributeKind::kScale: return 2;
    default: return 3;
  }
}

RigSchema schema_from_curves(const io::CurveClip& curves) {
  std::map<std::string, std::vector<Attribute>> bones;
  for (const auto& c : curves.curves) {
    const auto target = parse_data_path(c.data_path, curves.source);
    auto attr = attribute_for(target);
    auto& attrs = bones[target.controller];
    if (std::none_of(attrs.begin(), attrs.end(), [&](const Attribute& a) { return a.name == attr.name; })) {
      attrs.push_back(attr);
    }
  }
  RigSchema schema;
  for (auto& [bone, attrs] : bones) {
    std::stable_sort(attrs.begin(), attrs.end(), [](const Attribute& a, const Attribute& b) {
      return attribute_rank(a.kind) < attribute_rank(b.kind) || (attribute_rank(a.kind) == attribute_rank(b.kind) && a.name < b.name);
    });
    schema.add_controller({bone, attrs});
  }
  return schema;
}

}  // namespace

RigSchema union_schema(const std::vector<RigSchema>& schemas) {
  std::map<std::string, std::vector<Attribute>> bones;
  for (const auto& s : schemas) {
    for (const auto& c : s.controllers()) {
      auto& attrs = bones[c.name];
      for (const auto& a : c.attributes) {
        auto it = std::find_if(attrs.begin(), attrs.end(), [&](const Attribute& x) { return x.name == a.name; });
        if (it == attrs.end()) {
          attrs.push_back(a);
        } else if (it->kind != a.kind) {
          throw core::DataError("attribute '" + c.name + "." + a.name + "' is " + to_string(it->kind) +
                                " in one clip and " + to_string(a.kind) + " in another");
        } else {
          it->num_states = std::max(it->num_states, a.num_states);
        }
      }
    }
  }
  RigSchema out;
  for (auto& [name, attrs] : bones) {
    std::stable_sort(attrs.begin(), attrs.end(), [](const Attribute& a, const Attribute& b) {
      return attribute_rank(a.kind) < attribute_rank(b.kind) || (attribute_rank(a.kind) == attribute_rank(b.kind) && a.name < b.name);
    });
    out.add_controller({name, attrs});
  }
  return out;
}

Clip clip_from_curves(const io::CurveClip& curves, const RigSchema* target) {
  const int64_t N = curves.num_frames();
  if (N <= 0) throw core::DataError(curves.source + ": clip has no frames");
  Clip clip;
  clip.name = curves.name;
  clip.source = curves.source;
  clip.fps = curves.fps;
  clip.schema = target ? *target : schema_from_curves(curves);
  const int D = clip.schema.pose_dim();

  // Rest values first; curves overwrite the channels they animate.
  std::vector<double> raw(static_cast<size_t>(N) * D, 0.0);
  std::vector<char> is_euler(D, 0);
  for (const auto& s : clip.schema.slices()) {
    if (s.kind == AttributeKind::kScale) {
      for (int64_t t = 0; t < N; ++t) {
        for (int k = 0; k < 3; ++k) raw[t * D + s.offset + k] = 1.0;
      }
    }
  }
  // Rotations are gathered as quaternions (4 values) or Euler XYZ (3) and converted after.
  std::map<int, std::vector<double>> rotation_values;  // slice offset -> [N, 4]
  std::map<int, bool> rotation_is_euler;
  // Custom properties the schema declares discrete (FK/IK switches, selectors) are stepped
  // integer curves: evaluated, rounded, and carried beside p.
  std::map<std::string, int> discrete_index;
  for (const auto& d : clip.schema.discrete_slots()) {
    const auto& ctrl = clip.schema.controllers()[d.controller];
    discrete_index[curve_data_path(ctrl.name, ctrl.attributes[d.attribute].name, true)] = d.index;
  }
  clip.discrete = torch::zeros({N, clip.schema.discrete_dim()}, torch::kLong);
  auto discrete = clip.discrete.accessor<int64_t, 2>();
  for (const auto& c : curves.curves) {
    if (auto it = discrete_index.find(c.data_path); it != discrete_index.end()) {
      for (int64_t f = 0; f < N; ++f) {
        discrete[f][it->second] = std::llround(c.evaluate(static_cast<double>(curves.frame_start + f)));
      }
      continue;
    }
    const auto t = parse_data_path(c.data_path, curves.source);
    const auto attr = attribute_for(t);
    const int ci = clip.schema.find_controller(t.controller);
    if (ci < 0) {
      throw core::DataError(curves.source + ": curve '" + c.data_path + "' animates controller '" +
                            t.controller + "' which the rig schema does not have");
    }
    const auto& s = clip.schema.slice(t.controller, attr.name);
    std::vector<double> values(N);
    for (int64_t f = 0; f < N; ++f) values[f] = c.evaluate(static_cast<double>(curves.frame_start + f));
    if (attr.kind == AttributeKind::kRotation) {
      const bool euler = t.property == "rotation_euler";
      auto& q = rotation_values[s.offset];
      if (q.empty()) {
        q.assign(static_cast<size_t>(N) * 4, 0.0);
        if (!euler) {
          for (int64_t f = 0; f < N; ++f) q[f * 4] = 1.0;
        }
      }
      // Blender reads one of the two, by the rotation mode the file does not carry.
      if (auto known = rotation_is_euler.find(s.offset);
          known != rotation_is_euler.end() && known->second != euler) {
        throw core::DataError(curves.source + ": controller '" + t.controller +
                              "' has both rotation_quaternion and rotation_euler curves; keep the "
                              "ones of its rotation mode");
      }
      rotation_is_euler[s.offset] = euler;
      const int width = euler ? 3 : 4;
      if (c.array_index < 0 || c.array_index >= width) {
        throw core::DataError(curves.source + ": curve '" + c.data_path + "' has array_index " +
                              std::to_string(c.array_index));
      }
      for (int64_t f = 0; f < N; ++f) q[f * 4 + c.array_index] = values[f];
    } else {
      if (c.array_index < 0 || c.array_index >= s.width) {
        throw core::DataError(curves.source + ": curve '" + c.data_path + "' has array_index " +
                              std::to_string(c.array_index));
      }
      for (int64_t f = 0; f < N; ++f) raw[f * D + s.offset + c.array_index] = values[f];
    }
  }
  auto pose = torch::tensor(raw, torch::kDouble).view({N, D});
  for (const auto& s : clip.schema.slices()) {
    if (s.kind != AttributeKind::kRotation) continue;
    torch::Tensor sixd;
    auto it = rotation_values.find(s.offset);
    if (it == rotation_values.end()) {
      sixd = geometry::quat_to_sixd(torch::tensor({1.0, 0.0, 0.0, 0.0}, torch::kDouble)).expand({N, 6});
    } else {
      auto q = torch::tensor(it->second, torch::kDouble).view({N, 4});
      if (rotation_is_euler[s.offset]) {
        // Blender's XYZ mode applies X first: R = Rz(z) Ry(y) Rx(x), i.e. our "ZYX" on (z, y, x).
        auto xyz = q.narrow(1, 0, 3);
        sixd = geometry::matrix_to_sixd(geometry::euler_to_matrix(xyz.flip({1}), geometry::EulerOrder::kZYX));
      } else {
        sixd = geometry::quat_to_sixd(geometry::quat_normalize(q));
      }
    }
    pose.narrow(1, s.offset, 6).copy_(sixd);
  }
  check_finite(pose, curves.source);
  clip.pose = pose.to(torch::kFloat);
  for (int f : curves.key_frames) clip.production_keys.push_back(f);
  clip.root_controller = default_root_controller(clip.schema);
  return clip;
}

// ---------------------------------------------------------------------------------------------
// Normalisation

namespace {

/// The rig's translation scale S (StdFloors::translation): the largest std of a translation slot
/// that moves (std above float resolution of its values); when none moves, the largest |value| of
/// a translation slot (the rig's offsets); when every translation is 0, 1 file unit.
double translation_scale(const RigSchema& schema, const std::vector<double>& std,
                         const std::vector<double>& magnitude) {
  double moving = 0, size = 0;
  for (const auto& s : schema.slices()) {
    if (s.kind != AttributeKind::kTranslation) continue;
    for (int d = s.offset; d < s.offset + s.width; ++d) {
      if (std[d] > 1e-6 * magnitude[d]) moving = std::max(moving, std[d]);
      size = std::max(size, magnitude[d]);
    }
  }
  if (moving > 0) return moving;
  return size > 0 ? size : 1.0;
}

std::vector<double> as_doubles(const torch::Tensor& t) {
  auto c = t.to(torch::kDouble).contiguous();
  return std::vector<double>(c.data_ptr<double>(), c.data_ptr<double>() + c.numel());
}

}  // namespace

Normalizer Normalizer::fit(const std::vector<torch::Tensor>& training_poses,
                           const RigSchema& schema, const StdFloors& floors) {
  if (training_poses.empty()) throw core::DataError("cannot fit normalisation statistics on no clips");
  const int D = schema.pose_dim();
  std::vector<torch::Tensor> flat;
  for (const auto& p : training_poses) {
    if (p.size(-1) != D) {
      throw core::DataError("pose dimension " + std::to_string(p.size(-1)) + " does not match the rig's D = " +
                            std::to_string(D));
    }
    flat.push_back(p.reshape({-1, D}).to(torch::kDouble));
  }
  auto all = torch::cat(flat, 0);
  auto mean = as_doubles(all.mean(0));
  auto std = as_doubles(all.std(0, /*unbiased=*/false));
  const auto magnitude = as_doubles(all.abs().amax(0));
  const double translation_floor = floors.translation * translation_scale(schema, std, magnitude);
  const auto normalised = schema.normalised_mask();
  Normalizer n;
  std::vector<double> scale(D, 1.0);
  for (const auto& s : schema.slices()) {
    double floor = floors.scalar;
    if (s.kind == AttributeKind::kTranslation) floor = translation_floor;
    if (s.kind == AttributeKind::kRotation) floor = floors.rotation;
    if (s.kind == AttributeKind::kScale) floor = floors.scale;
    bool all_constant = true;
    for (int d = s.offset; d < s.offset + s.width; ++d) all_constant &= std[d] < floor;
    for (int d = s.offset; d < s.offset + s.width; ++d) {
      // A rotation is constant only as a whole block: half a 6D block interpolated and half
      // synthesised would not be a rotation.
      const bool constant = s.kind == AttributeKind::kRotation ? all_constant : std[d] < floor;
      if (constant) n.constant_.push_back(d);
      if (normalised[d]) {
        scale[d] = 3.0 * std::max(std[d], floor);
      } else {
        mean[d] = 0;
      }
    }
  }
  n.mean_ = torch::tensor(mean, torch::kDouble).to(torch::kFloat);
  n.scale_ = torch::tensor(scale, torch::kDouble).to(torch::kFloat);
  return n;
}

torch::Tensor Normalizer::normalise(const torch::Tensor& pose) const {
  return (pose - mean_.to(pose.dtype())) / scale_.to(pose.dtype());
}

torch::Tensor Normalizer::denormalise(const torch::Tensor& pose) const {
  return pose * scale_.to(pose.dtype()) + mean_.to(pose.dtype());
}

nlohmann::json Normalizer::to_json() const {
  nlohmann::json j = {{"mean", as_doubles(mean_)}, {"scale", as_doubles(scale_)}};
  // Only when there are some: statistics without constant slots keep their bytes.
  if (!constant_.empty()) j["constant"] = constant_;
  return j;
}

Normalizer Normalizer::from_json(const nlohmann::json& j) {
  Normalizer n;
  auto mean = j.at("mean").get<std::vector<double>>();
  auto scale = j.at("scale").get<std::vector<double>>();
  if (mean.size() != scale.size()) throw core::DataError("normaliser mean and scale differ in length");
  for (double s : scale) {
    if (!(s > 0) || !std::isfinite(s)) throw core::DataError("normaliser scale must be positive and finite");
  }
  for (double m : mean) {
    if (!std::isfinite(m)) throw core::DataError("normaliser mean must be finite");
  }
  // Statistics saved before constant slots existed have none.
  if (j.contains("constant")) n.constant_ = j.at("constant").get<std::vector<int64_t>>();
  const auto problem = slot_list_problem(n.constant_, static_cast<int64_t>(mean.size()));
  if (!problem.empty()) throw core::DataError("normaliser constant " + problem);
  n.mean_ = torch::tensor(mean, torch::kDouble).to(torch::kFloat);
  n.scale_ = torch::tensor(scale, torch::kDouble).to(torch::kFloat);
  return n;
}

void Normalizer::save(const std::string& path) const {
  std::ofstream out(path);
  if (!out) throw core::IoError("cannot write '" + path + "'");
  out << to_json().dump(1) << "\n";
}

Normalizer Normalizer::load(const std::string& path) {
  try {
    return from_json(nlohmann::json::parse(core::read_text_file(path)));
  } catch (const nlohmann::json::exception& e) {
    throw core::DataError(path + ": malformed normalisation statistics: " + e.what());
  }
}

torch::Tensor make_root_relative(const torch::Tensor& pose, const RigSchema& schema, int root_controller) {
  if (root_controller < 0) return pose;
  const auto& ctrl = schema.controllers().at(root_controller);
  auto out = pose.clone();
  for (const auto& a : ctrl.attributes) {
    if (a.kind != AttributeKind::kTranslation) continue;
    const auto& s = schema.slice(ctrl.name, a.name);
    auto slots = out.narrow(-1, s.offset, s.width);
    slots.sub_(slots.narrow(-2, 0, 1).clone());
  }
  return out;
}

torch::Tensor hold_discrete(const torch::Tensor& discrete, const std::vector<int64_t>& keys) {
  const int64_t N = discrete.size(0);
  std::vector<int64_t> prev(N, 0);
  size_t k = 0;
  int64_t last = keys.empty() ? 0 : keys.front();
  for (int64_t t = 0; t < N; ++t) {
    while (k < keys.size() && keys[k] <= t) last = keys[k++];
    prev[t] = last;
  }
  return discrete.index_select(0, torch::tensor(prev, torch::kLong));
}

}  // namespace aislib::rig
