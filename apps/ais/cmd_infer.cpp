// ais infer: in-betweens an animator's keyposes with a trained checkpoint and writes the dense
// animation as BVH, Blender F-curves (*.keys.json) or Maya .anim curves (docs/infer.md).
#include <fmt/format.h>
#include <fmt/ranges.h>
#include <torch/torch.h>

#include <chrono>
#include <filesystem>
#include <set>

#include "aislib/core/error.h"
#include "aislib/core/logging.h"
#include "aislib/infer/export.h"
#include "aislib/infer/inbetween.h"
#include "aislib/io/bvh.h"
#include "aislib/io/curves.h"
#include "aislib/models/precision.h"
#include "aislib/rig/clip.h"
#include "commands.h"
#include "infer_input.h"

namespace fs = std::filesystem;

namespace ais {
namespace {

using aislib::core::Error;
using aislib::core::ErrorClass;
namespace infer = aislib::infer;
namespace models = aislib::models;
namespace io = aislib::io;
namespace rig = aislib::rig;

bool ends_with(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() &&
         s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

struct InferArgs {
  InferInputArgs input;
  std::vector<std::string> fixes;
  bool locality = false;
  std::string out;
  bool keys_only = false;
  double beta_threshold = 0.5;
  std::string linear_unit;
  std::string precision = "fp32";
};

void run_infer(const InferArgs& a) {
  const auto t0 = std::chrono::steady_clock::now();
  const models::PrecisionGuard precision(
      models::resolve_precision(a.precision));
  auto model = load_model(a.input);
  auto in = load_infer_input(a.input, model);
  auto result = model.infer(in.clip, in.keys);
  if (!a.fixes.empty()) {
    std::vector<infer::Fix> fixes;
    for (const auto& spec : a.fixes) fixes.push_back(parse_fix(spec, in, model));
    result = model.retake(in.clip, result, fixes, a.locality);
  } else if (a.locality) {
    throw Error(ErrorClass::kUsage, "--locality needs at least one --fix");
  }

  infer::ExportOptions eo;
  eo.keys_only = a.keys_only;
  eo.beta_threshold = a.beta_threshold;
  const std::string& out = a.out;
  int64_t written_keys = result.clip.num_frames();
  if (ends_with(out, ".bvh")) {
    if (a.keys_only)
      throw Error(ErrorClass::kUsage,
                  "--keys-only applies to .keys.json and .anim output, not BVH");
    if (!result.clip.skeleton)
      throw Error(ErrorClass::kUsage, "BVH output needs a skeleton rig (a BVH input)");
    io::write_bvh(infer::result_to_bvh(result, in.bvh ? &*in.bvh : nullptr), out);
  } else if (ends_with(out, ".keys.json")) {
    auto curves = infer::result_to_curves(result, in.curves ? &*in.curves : nullptr, eo);
    written_keys = static_cast<int64_t>(curves.key_frames.size());
    io::write_curves(curves, out);
  } else if (ends_with(out, ".anim")) {
    const std::string unit = !a.linear_unit.empty() ? a.linear_unit : (in.curves ? "m" : "cm");
    auto anim = infer::result_to_anim(result, in.bvh ? &*in.bvh : nullptr, eo, unit);
    if (!anim.curves.empty()) written_keys = static_cast<int64_t>(anim.curves.front().keys.size());
    io::write_maya_anim(anim, out);
  } else {
    throw Error(ErrorClass::kUsage, "--out must end in .bvh, .keys.json or .anim: " + out);
  }
  const double total = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  fmt::print("{}: {} frames in-betweened from {} keyposes ({}), {} keyed frames written\n", out,
             result.clip.num_frames(), result.keys.size(), in.keys_source, written_keys);
  fmt::print("  keyposes: {}\n", fmt::join(result.keys, ","));
  if (in.clip.skeleton) {
    // How far the in-betweens are from the input's own frames (meaningful when the input is dense).
    auto gt = rig::joint_positions(in.clip), pred = rig::joint_positions(result.clip);
    auto err = (gt - pred).norm(2, -1).mean(-1);  // [N]
    auto mask = torch::ones({in.clip.num_frames()}, torch::kBool);
    mask.index_fill_(0, torch::tensor(result.keys, torch::kLong), false);
    fmt::print(
        "  keypose joint error {:.3g}, in-between mean joint position error vs input {:.4g} (file "
        "units)\n",
        err.index_select(0, torch::tensor(result.keys, torch::kLong)).max().item<double>(),
        mask.any().item<bool>() ? err.masked_select(mask).mean().item<double>() : 0.0);
  }
  fmt::print("  time: {:.3f} s total, {:.3f} s in the model\n", total, result.seconds);
}

}  // namespace

void register_infer(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "infer", "in-between keyposes with a trained model; write BVH, .keys.json or .anim");
  auto args = std::make_shared<InferArgs>();
  add_infer_input_options(cmd, args->input);
  cmd->add_option(
      "--fix", args->fixes,
      "retake: FRAME=from_input|POSE_FILE adds a corrected frame as a keypose (repeatable)");
  cmd->add_flag("--locality", args->locality,
                "a retake changes only the two segments next to each fixed frame");
  cmd->add_option("--out", args->out, "output file: .bvh, .keys.json or .anim")->required();
  cmd->add_flag(
      "--keys-only", args->keys_only,
      "write keys only at keyposes and where mean beta > --beta-threshold (synthesis dominates)");
  cmd->add_option("--beta-threshold", args->beta_threshold,
                  "keys-only threshold on the mean beta (default 0.5)");
  cmd->add_option("--linear-unit", args->linear_unit,
                  ".anim linearUnit (default cm for BVH, m for Blender curves)");
  cmd->add_option("--precision", args->precision,
                  "GEMM precision: fp32, or bf16 operands with fp32 accumulation (falls back to "
                  "fp32, with a warning, on CPUs without avx512_bf16)")
      ->check(CLI::IsMember(models::precision_names()))
      ->capture_default_str();
  cmd->callback([args] { run_infer(*args); });
}

}  // namespace ais
