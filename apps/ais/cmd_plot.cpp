// ais plot: PNG pictures through python/aislib/plot.py (matplotlib): controller curves like the
// paper's Figure 3, stick-figure strips of skeleton clips, training curves (docs/infer.md).
#include <fmt/format.h>
#include <torch/torch.h>

#include <filesystem>

#include "aislib/core/error.h"
#include "aislib/infer/inbetween.h"
#include "aislib/infer/plot.h"
#include "commands.h"
#include "infer_input.h"

namespace fs = std::filesystem;

namespace ais {
namespace {

namespace infer = aislib::infer;

struct PlotArgs {
  InferInputArgs input;
  std::string out;
  int64_t dims = 4;
  int64_t count = 8;
  int up = 1;
  std::string metrics;
};

void run_curves(const PlotArgs& a) {
  auto model = load_model(a.input);
  auto in = load_infer_input(a.input, model);
  auto r = model.infer(in.clip, in.keys);
  const auto dims = infer::most_moving_dims(in.clip.pose, a.dims);
  const auto title = fmt::format("{}: {} keyposes ({}), {} head", in.clip.name, r.keys.size(),
                                 in.keys_source, model.head_name());
  infer::run_plot("curves",
                  infer::curve_plot_data(in.clip.pose, r.clip.pose, r.alpha, r.beta, r.keys,
                                         model.schema().dimension_names(), dims, title),
                  a.out);
  fmt::print("{}: curves of {} dimensions\n", a.out, dims.size());
}

void run_strip(const PlotArgs& a) {
  auto model = load_model(a.input);
  auto in = load_infer_input(a.input, model);
  if (!in.clip.skeleton)
    throw aislib::core::Error(aislib::core::ErrorClass::kUsage, "ais plot strip needs a BVH input");
  auto r = model.infer(in.clip, in.keys);
  const auto title =
      fmt::format("{}: ground truth (colour, keyposes red) and prediction (grey)", in.clip.name);
  infer::run_plot("strip", infer::strip_plot_data(in.clip, r, a.count, a.up, title), a.out);
  fmt::print("{}: {} frames\n", a.out, a.count);
}

void run_training(const PlotArgs& a) {
  std::string path = a.metrics;
  if (fs::is_directory(path)) path = (fs::path(path) / "metrics.jsonl").string();
  if (!fs::is_regular_file(path)) throw aislib::core::IoError("no metrics file '" + path + "'");
  infer::run_plot_file("training", path, a.out);
  fmt::print("{}: training curves of {}\n", a.out, path);
}

}  // namespace

void register_plot(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "plot", "PNG pictures: controller curves, stick-figure strips, training curves");
  cmd->require_subcommand(1);
  auto args = std::make_shared<PlotArgs>();

  auto* curves =
      cmd->add_subcommand("curves", "ground truth, prediction, keyposes (dotted), alpha and beta");
  add_infer_input_options(curves, args->input);
  curves->add_option("--out", args->out, "PNG file")->required();
  curves->add_option("--dims", args->dims,
                     "number of pose dimensions (those that move most; default 4)");
  curves->callback([args] { run_curves(*args); });

  auto* strip = cmd->add_subcommand(
      "strip", "stick figures of a BVH clip: ground truth in colour, prediction grey");
  add_infer_input_options(strip, args->input);
  strip->add_option("--out", args->out, "PNG file")->required();
  strip->add_option("--count", args->count,
                    "frames drawn, spread over the keypose span (default 8)");
  strip->add_option("--up", args->up, "the up axis: 0, 1 (LaFAN1, default) or 2 (Blender rigs)");
  strip->callback([args] { run_strip(*args); });

  auto* training =
      cmd->add_subcommand("training", "loss and validation STL1 from a run's metrics.jsonl");
  training->add_option("metrics", args->metrics, "run folder or metrics.jsonl")->required();
  training->add_option("--out", args->out, "PNG file")->required();
  training->callback([args] { run_training(*args); });
}

}  // namespace ais
