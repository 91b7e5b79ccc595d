#pragma once
// Data for the pictures python/aislib/plot.py draws, and running it (docs/infer.md).

#include <torch/types.h>

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "aislib/infer/inbetween.h"

namespace aislib::infer {

/// Curve-plot data: pose dimensions `dims` of ground truth gt [N, D] (may be undefined),
/// prediction pred [N, D], alpha/beta [N, D] (may be undefined), keyposes, slot names.
nlohmann::json curve_plot_data(const torch::Tensor& gt, const torch::Tensor& pred,
                               const torch::Tensor& alpha, const torch::Tensor& beta,
                               const std::vector<int64_t>& keys,
                               const std::vector<std::string>& names,
                               const std::vector<int64_t>& dims, const std::string& title);

/// The `count` dimensions whose ground truth moves most between keyposes (largest standard
/// deviation over frames, rotation and translation slots alike), in slot order.
std::vector<int64_t> most_moving_dims(const torch::Tensor& gt, int64_t count);

/// Stick-figure data for a skeleton clip: joint positions of both clips at `count` frames evenly
/// spread over the keypose span (keyposes among them marked), the parents and the up axis.
nlohmann::json strip_plot_data(const rig::Clip& ground_truth, const InferResult& result,
                               int64_t count, int up_axis, const std::string& title);

/// plot.py: $AISLIB_PLOT_SCRIPT, else python/aislib/plot.py found next to the running executable
/// (<exe>/../python/aislib/plot.py in a build tree, <exe>/../../python/aislib/plot.py in the
/// source tree). Throws core::IoError listing the places tried.
std::string find_plot_script();

/// Writes `data` beside `png` (png + ".json") and runs `python3 plot.py KIND data png` with
/// /usr/bin/python3 (or $AISLIB_PYTHON). kind "training" takes a metrics.jsonl path as data_path
/// instead. Throws core::Error when the script fails or the PNG is missing.
void run_plot(const std::string& kind, const nlohmann::json& data, const std::string& png);
void run_plot_file(const std::string& kind, const std::string& data_path, const std::string& png);

}  // namespace aislib::infer

namespace aislib::infer {

/// The curve plot of one sequence in a model's own (normalised) pose space: runs the checkpoint
/// on pose [N, D] with `keys` and draws the `dims` most moving dimensions (ground truth,
/// prediction, keyposes, alpha, beta) to `png`. Used by `ais run` beside its results table.
void plot_sequence_curves(const std::string& checkpoint, const torch::Tensor& pose,
                          const std::vector<int64_t>& keys, const std::string& title,
                          const std::string& png, int64_t dims = 4);

}  // namespace aislib::infer
