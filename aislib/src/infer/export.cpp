#include "aislib/infer/export.h"

#include <torch/torch.h>

#include <cmath>
#include <map>
#include <set>

#include "aislib/core/error.h"
#include "aislib/geometry/rotations.h"
#include "aislib/rig/curve_paths.h"

namespace aislib::infer {
namespace {

constexpr double kPi = 3.14159265358979323846;

double wrap_near(double a, double ref) { return a + 360.0 * std::round((ref - a) / 360.0); }

bool is_rotation(io::BvhChannel c) {
  return c == io::BvhChannel::kXrotation || c == io::BvhChannel::kYrotation ||
         c == io::BvhChannel::kZrotation;
}

/// Per joint, the motion columns of its rotation channels in channel order.
std::vector<std::vector<int>> rotation_columns(const io::BvhClip& bvh) {
  std::vector<std::vector<int>> out(bvh.joints.size());
  for (size_t j = 0; j < bvh.joints.size(); ++j) {
    const int base = bvh.channel_offset(static_cast<int>(j));
    for (size_t c = 0; c < bvh.joints[j].channels.size(); ++c) {
      if (is_rotation(bvh.joints[j].channels[c])) out[j].push_back(base + static_cast<int>(c));
    }
  }
  return out;
}

std::vector<double> column(const torch::Tensor& t) {
  auto c = t.to(torch::kDouble).contiguous();
  return {c.data_ptr<double>(), c.data_ptr<double>() + c.numel()};
}

/// Euler angles (degrees) of a 6D block [N, 6] in `order`, unwrapped over time.
std::vector<std::array<double, 3>> euler_track(const torch::Tensor& sixd,
                                               geometry::EulerOrder order) {
  auto e = (geometry::matrix_to_euler(geometry::sixd_to_matrix(sixd.to(torch::kDouble)), order) *
            (180.0 / kPi))
               .contiguous();
  const int64_t N = e.size(0);
  std::vector<std::array<double, 3>> out(N);
  const double* p = e.data_ptr<double>();
  for (int64_t t = 0; t < N; ++t) {
    out[t] = {p[3 * t], p[3 * t + 1], p[3 * t + 2]};
    if (t > 0) out[t] = unwrap_euler_degrees(out[t], out[t - 1]);
  }
  return out;
}

struct Channel {
  std::string controller;
  std::string attribute;  // schema attribute name
  rig::AttributeKind kind = rig::AttributeKind::kTranslation;
  int index = 0;  // component
  std::vector<double> values;
};

/// Catmull-Rom handles (1/3 of each neighbouring segment) for keys at `frames` with `values`;
/// flat at both ends.
void bezier_handles(std::vector<io::CurveKey>& keys) {
  const size_t K = keys.size();
  for (size_t k = 0; k < K; ++k) {
    double slope = 0;
    if (k > 0 && k + 1 < K) {
      slope = (keys[k + 1].value - keys[k - 1].value) / (keys[k + 1].frame - keys[k - 1].frame);
    }
    const double left = k > 0 ? (keys[k].frame - keys[k - 1].frame) / 3.0 : 1.0 / 3.0;
    const double right = k + 1 < K ? (keys[k + 1].frame - keys[k].frame) / 3.0 : 1.0 / 3.0;
    keys[k].handle_left = {keys[k].frame - left, keys[k].value - slope * left};
    keys[k].handle_right = {keys[k].frame + right, keys[k].value + slope * right};
  }
}

std::vector<int64_t> export_frames(const InferResult& result, const ExportOptions& options) {
  if (options.keys_only) return synthesis_frames(result, options.beta_threshold);
  std::vector<int64_t> all(static_cast<size_t>(result.clip.num_frames()));
  for (size_t t = 0; t < all.size(); ++t) all[t] = static_cast<int64_t>(t);
  return all;
}

}  // namespace

std::array<double, 3> unwrap_euler_degrees(const std::array<double, 3>& angles,
                                           const std::array<double, 3>& reference,
                                           bool both_solutions) {
  std::array<double, 3> a, b;
  for (int k = 0; k < 3; ++k) a[k] = wrap_near(angles[k], reference[k]);
  if (!both_solutions) return a;
  b[0] = wrap_near(angles[0] + 180.0, reference[0]);
  b[1] = wrap_near(180.0 - angles[1], reference[1]);
  b[2] = wrap_near(angles[2] + 180.0, reference[2]);
  double da = 0, db = 0;
  for (int k = 0; k < 3; ++k) {
    da += std::abs(a[k] - reference[k]);
    db += std::abs(b[k] - reference[k]);
  }
  return db < da ? b : a;
}

io::BvhClip result_to_bvh(const InferResult& result, const io::BvhClip* input) {
  auto out = rig::clip_to_bvh(result.clip);
  const int64_t N = out.num_frames;
  const int C = out.num_channels();
  std::set<int64_t> keys(result.keys.begin(), result.keys.end());
  if (input) {
    if (input->num_frames != N || input->num_channels() != C) {
      throw core::DataError(
          "result_to_bvh: the input BVH has another frame or channel count than the result");
    }
    for (int64_t k : keys) {
      std::copy(input->motion.begin() + k * C, input->motion.begin() + (k + 1) * C,
                out.motion.begin() + k * C);
    }
  }
  // Continuity through the (possibly replaced) keypose rows: each in-between follows its
  // predecessor.
  const auto columns = rotation_columns(out);
  for (int64_t t = 1; t < N; ++t) {
    if (keys.count(t)) continue;
    double* cur = out.motion.data() + t * C;
    const double* prev = out.motion.data() + (t - 1) * C;
    for (const auto& cols : columns) {
      if (cols.empty()) continue;
      std::array<double, 3> a{0, 0, 0}, r{0, 0, 0};
      for (size_t k = 0; k < cols.size(); ++k) {
        a[k] = cur[cols[k]];
        r[k] = prev[cols[k]];
      }
      const auto u = unwrap_euler_degrees(a, r, cols.size() == 3);
      for (size_t k = 0; k < cols.size(); ++k) cur[cols[k]] = u[k];
    }
  }
  return out;
}

io::CurveClip result_to_curves(const InferResult& result, const io::CurveClip* input,
                               const ExportOptions& options) {
  const auto& clip = result.clip;
  const auto& schema = clip.schema;
  const int64_t N = clip.num_frames();
  io::CurveClip out;
  out.name = input ? input->name : clip.name;
  out.source = input ? input->source : clip.source;
  out.source_blend = input ? input->source_blend : "";
  out.fps = input ? input->fps : clip.fps;
  out.frame_start = input ? input->frame_start : 0;
  out.frame_end = out.frame_start + static_cast<int>(N) - 1;
  const auto frames = export_frames(result, options);
  std::set<int64_t> keys(result.keys.begin(), result.keys.end());
  auto pose = clip.pose.to(torch::kDouble);

  // Bones' curves are pose.bones["NAME"].PROP, the armature object's own are PROP.
  using rig::curve_data_path;
  auto input_has = [&](const std::string& path) {
    for (int index = 0; input && index < 4; ++index) {
      if (io::find_curve(*input, path, index)) return true;
    }
    return false;
  };
  auto add_curve = [&](const std::string& path, int index, std::vector<double> values,
                       bool stepped) {
    io::FCurve curve;
    curve.data_path = path;
    curve.array_index = index;
    const io::FCurve* source = input ? io::find_curve(*input, path, index) : nullptr;
    if (source) {
      curve.group = source->group;
      // Keyposes keep the input curve's values exactly.
      for (int64_t k : keys) values[k] = source->evaluate(static_cast<double>(out.frame_start + k));
    }
    for (int64_t f : frames) {
      io::CurveKey key;
      key.frame = static_cast<double>(out.frame_start + f);
      key.value = values[f];
      key.interpolation = stepped             ? io::KeyInterpolation::kConstant
                          : options.keys_only ? io::KeyInterpolation::kBezier
                                              : io::KeyInterpolation::kLinear;
      key.handle_left = {key.frame, key.value};
      key.handle_right = {key.frame, key.value};
      curve.keys.push_back(key);
    }
    if (options.keys_only && !stepped) bezier_handles(curve.keys);
    out.curves.push_back(std::move(curve));
  };

  for (const auto& s : schema.slices()) {
    const auto& ctrl = schema.controllers()[s.controller];
    const auto& attr = ctrl.attributes[s.attribute];
    auto block = pose.narrow(1, s.offset, s.width);
    if (s.kind == rig::AttributeKind::kTranslation || s.kind == rig::AttributeKind::kScale) {
      const std::string prop = s.kind == rig::AttributeKind::kTranslation ? "location" : "scale";
      for (int k = 0; k < 3; ++k)
        add_curve(curve_data_path(ctrl.name, prop), k, column(block.select(1, k)), false);
    } else if (s.kind == rig::AttributeKind::kScalar) {
      add_curve(curve_data_path(ctrl.name, attr.name, true), 0, column(block.select(1, 0)), false);
    } else {
      const bool euler = input_has(curve_data_path(ctrl.name, "rotation_euler"));
      if (euler) {
        // Blender XYZ: R = Rz(z) Ry(y) Rx(x), our "ZYX" on (z, y, x); radians.
        auto track = euler_track(block, geometry::EulerOrder::kZYX);
        for (int k = 0; k < 3; ++k) {
          std::vector<double> v(N);
          for (int64_t t = 0; t < N; ++t) v[t] = track[t][2 - k] * (kPi / 180.0);
          add_curve(curve_data_path(ctrl.name, "rotation_euler"), k, v, false);
        }
      } else {
        auto q = geometry::quat_fix_sign_continuity(geometry::sixd_to_quat(block), 0);
        // The keyposes' own quaternion signs come from the input; follow them.
        const std::string path = curve_data_path(ctrl.name, "rotation_quaternion");
        if (input_has(path)) {
          auto acc = q.accessor<double, 2>();
          std::vector<double> ref(4);
          for (int64_t t = 0; t < N; ++t) {
            if (keys.count(t)) {
              for (int c = 0; c < 4; ++c) {
                const auto* src = io::find_curve(*input, path, c);
                ref[c] = src ? src->evaluate(static_cast<double>(out.frame_start + t)) : acc[t][c];
              }
            } else if (t > 0) {
              double dot = 0;
              for (int c = 0; c < 4; ++c) dot += acc[t][c] * acc[t - 1][c];
              if (dot < 0) {
                for (int c = 0; c < 4; ++c) acc[t][c] = -acc[t][c];
              }
              continue;
            } else {
              continue;
            }
            double dot = 0;
            for (int c = 0; c < 4; ++c) dot += acc[t][c] * ref[c];
            if (dot < 0) {
              for (int c = 0; c < 4; ++c) acc[t][c] = -acc[t][c];
            }
          }
        }
        for (int k = 0; k < 4; ++k) add_curve(path, k, column(q.select(1, k)), false);
      }
    }
  }
  for (const auto& d : schema.discrete_slots()) {
    const auto& ctrl = schema.controllers()[d.controller];
    std::vector<double> v(N);
    auto col = clip.discrete.select(1, d.index).contiguous();
    for (int64_t t = 0; t < N; ++t) v[t] = static_cast<double>(col[t].item<int64_t>());
    add_curve(curve_data_path(ctrl.name, ctrl.attributes[d.attribute].name, true), 0, v, true);
  }
  out.key_frames = io::curve_key_frames(out.curves, out.frame_start);
  return out;
}

io::AnimFile result_to_anim(const InferResult& result, const io::BvhClip* input,
                            const ExportOptions& options, const std::string& linear_unit) {
  const auto& clip = result.clip;
  const auto& schema = clip.schema;
  const int64_t N = clip.num_frames();
  io::AnimFile file;
  file.fps = clip.fps;
  file.linear_unit = linear_unit;
  file.start_time = 0;
  file.end_time = static_cast<double>(N - 1);
  const auto frames = export_frames(result, options);
  std::set<int64_t> keys(result.keys.begin(), result.keys.end());
  auto pose = clip.pose.to(torch::kDouble);
  std::optional<io::BvhClip> bvh;
  if (clip.skeleton) bvh = result_to_bvh(result, input);
  std::map<std::string, int> next_index;

  auto add = [&](const std::string& node, const std::string& parent, const std::string& leaf,
                 io::AnimOutput output, const std::vector<double>& values, bool stepped) {
    io::AnimCurve c;
    c.node = node;
    c.attr_name = leaf;
    c.attr_path = parent.empty() ? leaf : parent + "." + leaf;
    c.attr_index = next_index[node]++;
    c.output = output;
    for (int64_t f : frames) {
      io::AnimKey k;
      k.time = static_cast<double>(f);
      k.value = values[f];
      const std::string tangent = stepped ? "step" : options.keys_only ? "spline" : "linear";
      k.in_tangent = stepped ? "linear" : tangent;
      k.out_tangent = tangent;
      k.breakdown = options.keys_only && !keys.count(f);
      c.keys.push_back(k);
    }
    file.curves.push_back(std::move(c));
  };
  static const char* xyz[] = {"X", "Y", "Z"};
  for (const auto& s : schema.slices()) {
    const auto& ctrl = schema.controllers()[s.controller];
    const auto& attr = ctrl.attributes[s.attribute];
    auto block = pose.narrow(1, s.offset, s.width);
    if (s.kind == rig::AttributeKind::kTranslation || s.kind == rig::AttributeKind::kScale) {
      const std::string parent = s.kind == rig::AttributeKind::kTranslation ? "translate" : "scale";
      const auto out = s.kind == rig::AttributeKind::kTranslation ? io::AnimOutput::kLinear
                                                                  : io::AnimOutput::kUnitless;
      for (int k = 0; k < 3; ++k) {
        std::vector<double> v = column(block.select(1, k));
        if (bvh && s.kind == rig::AttributeKind::kTranslation) {
          // The BVH's position channels (exact at keyposes when the source is given).
          const int j = bvh->find_joint(ctrl.name);
          const int base = j >= 0 ? bvh->channel_offset(j) : -1;
          for (size_t c = 0; j >= 0 && c < bvh->joints[j].channels.size(); ++c) {
            if (static_cast<int>(bvh->joints[j].channels[c]) == k) {
              for (int64_t t = 0; t < N; ++t)
                v[t] = bvh->motion[t * bvh->num_channels() + base + c];
            }
          }
        }
        add(ctrl.name, parent, parent + xyz[k], out, v, false);
      }
    } else if (s.kind == rig::AttributeKind::kScalar) {
      add(ctrl.name, "", attr.name, io::AnimOutput::kUnitless, column(block.select(1, 0)), false);
    } else {
      std::vector<std::array<double, 3>> xyz_deg(N);
      bool from_bvh = false;
      if (bvh) {
        const int j = bvh->find_joint(ctrl.name);
        const auto& ch = j >= 0 ? bvh->joints[j].channels : std::vector<io::BvhChannel>{};
        std::vector<int> rot;
        for (size_t c = 0; c < ch.size(); ++c) {
          if (is_rotation(ch[c])) rot.push_back(static_cast<int>(c));
        }
        if (rot.size() == 3 && ch[rot[0]] == io::BvhChannel::kZrotation &&
            ch[rot[1]] == io::BvhChannel::kYrotation && ch[rot[2]] == io::BvhChannel::kXrotation) {
          const int base = bvh->channel_offset(j), C = bvh->num_channels();
          for (int64_t t = 0; t < N; ++t) {
            for (int k = 0; k < 3; ++k) xyz_deg[t][2 - k] = bvh->motion[t * C + base + rot[k]];
          }
          from_bvh = true;
        }
      }
      if (!from_bvh) {
        auto track = euler_track(block, geometry::EulerOrder::kZYX);  // (z, y, x)
        for (int64_t t = 0; t < N; ++t) xyz_deg[t] = {track[t][2], track[t][1], track[t][0]};
      }
      for (int k = 0; k < 3; ++k) {
        std::vector<double> v(N);
        for (int64_t t = 0; t < N; ++t) v[t] = xyz_deg[t][k];
        add(ctrl.name, "rotate", std::string("rotate") + xyz[k], io::AnimOutput::kAngular, v,
            false);
      }
    }
  }
  for (const auto& d : schema.discrete_slots()) {
    const auto& ctrl = schema.controllers()[d.controller];
    std::vector<double> v(N);
    auto col = clip.discrete.select(1, d.index).to(torch::kDouble).contiguous();
    for (int64_t t = 0; t < N; ++t) v[t] = col.data_ptr<double>()[t];
    add(ctrl.name, "", ctrl.attributes[d.attribute].name, io::AnimOutput::kUnitless, v, true);
  }
  return file;
}

}  // namespace aislib::infer
