#include "aislib/infer/input.h"

#include <torch/torch.h>

#include <filesystem>
#include <set>

#include "aislib/core/error.h"
#include "aislib/core/logging.h"
#include "aislib/data/synthetic.h"
#include "aislib/schedules/dba.h"
#include "aislib/schedules/eval_sets.h"

namespace fs = std::filesystem;

namespace aislib::infer {
namespace {

bool ends_with(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() &&
         s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

std::string join(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : ", ") + x;
  return s;
}

}  // namespace

rig::Clip curves_on_rig(const io::CurveClip& curves, const rig::RigSchema& schema,
                        bool allow_missing) {
  const auto own = rig::clip_from_curves(curves).schema;
  std::vector<std::string> extra, missing;
  for (const auto& c : own.controllers()) {
    if (schema.find_controller(c.name) < 0) extra.push_back(c.name);
  }
  for (const auto& c : schema.controllers()) {
    if (own.find_controller(c.name) < 0) missing.push_back(c.name);
  }
  if (!extra.empty() || (!allow_missing && !missing.empty())) {
    // A rig error names both sides, the controllers it lacks as well as the extra ones.
    std::string msg = "the rig does not match the checkpoint's schema: ";
    if (!extra.empty()) msg += "extra controllers: " + join(extra);
    if (!missing.empty())
      msg += std::string(extra.empty() ? "" : "; ") + "missing controllers: " + join(missing);
    throw core::DataError(msg + " (" + rig_counts(own, schema) + ")");
  }
  if (!missing.empty()) {
    // An action often keys only some of the rig's controllers; the rest hold their rest pose.
    core::log_warn(
        "{} of the checkpoint's {} controllers are not animated by the input and take "
        "rest values: {}",
        missing.size(), schema.controllers().size(), join(missing));
  }
  return rig::clip_from_curves(curves, &schema);
}

Input load_input(const std::string& path, const Inbetweener& model, const InputOptions& options) {
  Input in;
  const auto& schema = model.schema();
  std::vector<int64_t> production;
  if (fs::is_directory(path)) {
    if (!fs::exists(fs::path(path) / "synthetic.json")) {
      throw core::IoError(path +
                          ": a folder input must be a generated dataset (with synthetic.json)");
    }
    auto dataset = data::read_synthetic_dataset(path);
    if (dataset.clips.empty()) throw core::DataError(path + ": the generated dataset has no clips");
    size_t index = 0;
    if (!options.clip.empty()) {
      index = dataset.clips.size();
      for (size_t i = 0; i < dataset.clips.size(); ++i) {
        if (dataset.clips[i].name == options.clip) index = i;
      }
      if (index == dataset.clips.size())
        throw core::DataError(path + ": no generated clip named '" + options.clip + "'");
    }
    in.clip = dataset.clips[index];
    infer::check_rig(in.clip.schema, schema);
    in.curves = io::read_curves(in.clip.source.empty()
                                    ? (fs::path(path) / (in.clip.name + ".keys.json")).string()
                                    : in.clip.source);
  } else if (ends_with(path, ".bvh")) {
    in.bvh = io::read_bvh(path);
    in.clip = rig::clip_from_bvh(*in.bvh, path);
    check_rig(in.clip.schema, schema);
  } else if (ends_with(path, ".keys.json")) {
    in.curves = io::read_curves(path);
    in.clip = curves_on_rig(*in.curves, schema, options.allow_missing);
  } else {
    throw core::Error(
        core::ErrorClass::kUsage,
        "--input must be a .bvh, a .keys.json or a generated dataset folder: " + path);
  }
  const int64_t N = in.clip.num_frames();
  if (!options.keys.empty()) {
    if (!options.keys_from.empty())
      throw core::Error(core::ErrorClass::kUsage, "give --keys or --keys-from, not both");
    in.keys = options.keys;
    in.keys_source = "keys";
  } else if (options.keys_from == "dba") {
    const auto* norm = model.checkpoint().normalizer ? &*model.checkpoint().normalizer : nullptr;
    in.keys = schedules::dba_keyposes(schedules::schedule_input(in.clip, norm).speed_features());
    in.keys_source = "dba";
  } else if (options.keys_from == "production" || (options.keys_from.empty() && !in.bvh)) {
    in.keys = in.clip.production_keys;
    if (in.keys.empty())
      throw core::DataError(path + ": the input has no production keys; give --keys");
    in.keys_source = "production";
  } else if (!options.keys_from.empty()) {
    in.keys = read_key_file(options.keys_from);
    in.keys_source = options.keys_from;
  } else {
    throw core::Error(core::ErrorClass::kUsage,
                      "a BVH input needs --keys FRAMES or --keys-from dba|FILE");
  }
  validate_keys(in.keys, N);
  return in;
}

Fix parse_fix(const std::string& spec, const Input& input, const Inbetweener& model) {
  const auto eq = spec.find('=');
  if (eq == std::string::npos)
    throw core::Error(core::ErrorClass::kUsage,
                      "--fix expects FRAME=from_input|POSE_FILE, got '" + spec + "'");
  Fix fix;
  try {
    size_t used = 0;
    fix.frame = std::stoll(spec.substr(0, eq), &used);
    if (used != eq) throw std::invalid_argument("frame");
  } catch (const std::exception&) {
    throw core::Error(core::ErrorClass::kUsage,
                      "--fix: '" + spec.substr(0, eq) + "' is not a frame number");
  }
  const int64_t N = input.clip.num_frames();
  if (fix.frame < 0 || fix.frame >= N) {
    throw core::DataError("fixed frame " + std::to_string(fix.frame) + " is out of range [0, " +
                          std::to_string(N - 1) + "]");
  }
  const std::string source = spec.substr(eq + 1);
  if (source == "from_input") {
    fix.pose = input.clip.pose[fix.frame].clone();
    if (input.clip.discrete.defined() && input.clip.discrete.size(1) > 0)
      fix.discrete = input.clip.discrete[fix.frame].clone();
    return fix;
  }
  rig::Clip pose_clip;
  if (ends_with(source, ".bvh")) {
    pose_clip = rig::clip_from_bvh(io::read_bvh(source), source);
    check_rig(pose_clip.schema, model.schema());
  } else if (ends_with(source, ".keys.json")) {
    pose_clip = curves_on_rig(io::read_curves(source), model.schema(), true);
  } else {
    throw core::Error(core::ErrorClass::kUsage,
                      "--fix: the pose file must be a .bvh or a .keys.json: " + source);
  }
  const int64_t f = pose_clip.num_frames() == N ? fix.frame : 0;
  fix.pose = pose_clip.pose[f].clone();
  if (pose_clip.discrete.defined() && pose_clip.discrete.size(1) > 0)
    fix.discrete = pose_clip.discrete[f].clone();
  return fix;
}

}  // namespace aislib::infer
