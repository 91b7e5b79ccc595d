#pragma once
// The LaFAN1 benchmark protocol (Harvey et al. 2020, official evaluation code of the dataset):
// windows, preprocessing, training statistics, the Zero-V and Interp baselines, and L2P / L2Q /
// NPSS per transition length. Quaternions are w-first with the Hamilton product. See
// docs/metrics.md ("LaFAN1 protocol") and docs/benchmarks.md.

#include <torch/types.h>

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "aislib/eval/baselines.h"
#include "aislib/rig/clip.h"
#include "aislib/rig/schema.h"

namespace aislib::eval {

struct Lafan1Options {
  std::vector<std::string> train_subjects = {"subject1", "subject2", "subject3", "subject4"};
  std::string test_subject = "subject5";
  int64_t stats_window = 50;  ///< training-statistics windows
  int64_t stats_stride = 20;
  int64_t test_window = 65;
  int64_t test_stride = 40;
  int64_t past = 10;    ///< context frames 0..past-1; the first keyframe is past-1
  int64_t future = 10;  ///< frames after the gap: transition n uses the first past+n+future frames
  std::vector<int64_t> gaps = {5, 15, 30, 45};
};

/// The LaFAN1 files of a folder whose subject (the name's part after the last '_') is one of
/// `subjects`, sorted by name. Throws IoError if the folder is missing or none matches.
std::vector<std::string> lafan1_files(const std::string& folder,
                                      const std::vector<std::string>& subjects);

/// The skeleton the benchmark runs FK with.
struct Lafan1Skeleton {
  std::vector<std::string> joint_names;
  std::vector<int64_t> parents;
  torch::Tensor offsets;  ///< [J, 3] float64, local offsets (the root's is unused)
};

/// Preprocessed windows: local quaternions sign-continuous over each clip (fixed at load, before
/// windowing), then per window the mean root XZ subtracted and the window rotated about Y so that
/// the root faces +X at frame past-1.
struct Lafan1Windows {
  torch::Tensor local_quats;       ///< [W, T, J, 4] float64
  torch::Tensor root_positions;    ///< [W, T, 3] float64, cm
  std::vector<std::string> clips;  ///< per window, the clip name
  std::vector<int64_t> starts;     ///< per window, its first frame in the clip
  int64_t size() const { return static_cast<int64_t>(starts.size()); }
};

/// Reads the files and cuts windows of `window` frames every `stride` frames while
/// start + window < frames (the benchmark's condition). `skeleton`, when given, receives the
/// skeleton of the first file (its offsets: the first window's).
Lafan1Windows lafan1_windows(const std::vector<std::string>& files, int64_t window, int64_t stride,
                             int64_t past, Lafan1Skeleton* skeleton = nullptr);

/// Everything the evaluation needs.
struct Lafan1Benchmark {
  Lafan1Options options;
  /// Joints and parents of the data; offsets of the first training window, used for every FK
  /// (statistics and test) as the benchmark does for non-root joints.
  Lafan1Skeleton skeleton;
  torch::Tensor position_mean;  ///< [J*3]: global positions of the training windows, per coordinate
  torch::Tensor position_std;   ///< [J*3], population std (over windows and frames)
  int64_t train_windows = 0;
  Lafan1Windows test;
};

/// Statistics windows from `train_files`, test windows from `test_files`.
Lafan1Benchmark load_lafan1(const std::vector<std::string>& train_files,
                            const std::vector<std::string>& test_files,
                            const Lafan1Options& options = {});
/// The official split of a LaFAN1 folder (train subjects 1-4, test subject 5).
Lafan1Benchmark load_lafan1(const std::string& folder, const Lafan1Options& options = {});

/// What a predictor may see for one transition length: frames 0..past+gap of every test window,
/// with the transition frames [past, past+gap) zeroed. Frame past-1 and frame past+gap are the
/// keyframes.
struct Lafan1Query {
  int64_t gap = 0;
  int64_t past = 10;
  torch::Tensor local_quats;     ///< [W, past+gap+1, J, 4]
  torch::Tensor root_positions;  ///< [W, past+gap+1, 3]
  const Lafan1Skeleton* skeleton = nullptr;
};

/// The transition frames [past, past+gap).
struct Lafan1Prediction {
  torch::Tensor local_quats;     ///< [W, gap, J, 4]
  torch::Tensor root_positions;  ///< [W, gap, 3]
};

using Lafan1Predictor = std::function<Lafan1Prediction(const Lafan1Query&)>;

struct Lafan1GapResult {
  int64_t gap = 0;
  int64_t windows = 0;
  double l2p = 0;
  double l2q = 0;
  double npss = 0;
};

/// The query a predictor gets for one gap (exposed for tests and tools).
Lafan1Query lafan1_query(const Lafan1Benchmark& bench, int64_t gap);

/// Scores a predictor for every gap of the options: FK of the predicted and true transition
/// frames with the benchmark skeleton, then L2P (normalised by the training statistics), L2Q and
/// NPSS (global quaternions flattened to [W, gap, 4J]).
std::vector<Lafan1GapResult> evaluate_lafan1(const Lafan1Benchmark& bench,
                                             const Lafan1Predictor& predictor);

/// Zero-V: every transition frame repeats frame past-1.
Lafan1Predictor lafan1_zero_velocity();
/// Interp, as the benchmark's utils.interpolate_local: root LERP and local-quaternion SLERP
/// between frames past-1 and past+gap at the float32 weights linspace(0, 1, gap+2) without the
/// ends; both keys and every result normalised (q / (|q| + 1e-8)), plain lerp where
/// 1 - |q0·q1| < 0.01.
Lafan1Predictor lafan1_interp();

/// The benchmark's own definition of a classical baseline of make_baseline's names
/// (case-insensitive): "zero_velocity" / "step" -> Zero-V, "slerp" -> Interp. The others (linear,
/// spline, ...) have none and give std::nullopt: score them through lafan1_from_predictor. Every
/// path that scores a baseline on LaFAN1 (ais eval, ais run) takes it from here.
std::optional<Lafan1Predictor> lafan1_baseline(const std::string& name);

/// The rig of LaFAN1 poses, laid out as rig::clip_from_bvh does: one controller per joint named
/// after it with "rotate" (6D), and "translate" before it on the root.
rig::RigSchema lafan1_schema(const Lafan1Skeleton& skeleton);

/// Local quaternions [..., T, J, 4] and root positions [..., T, 3] as pose vectors [..., T, D] of
/// `schema` (controllers looked up by joint name; other slots 0). Throws DataError if the schema
/// lacks a joint's rotation or the root's translation.
torch::Tensor lafan1_to_pose(const torch::Tensor& local_quats, const torch::Tensor& root_positions,
                             const Lafan1Skeleton& skeleton, const rig::RigSchema& schema);

/// A pose-space predictor (a model or a baseline) on LaFAN1. Each query becomes pose sequences of
/// past+gap+1 frames with keyposes at 0..past-1 and past+gap; the root translation is made
/// relative to frame 0 and, with a normaliser, normalised (then undone on the output). Predicted
/// 6D rotations go back to quaternions whose signs are made continuous from frame past-1.
Lafan1Predictor lafan1_from_predictor(Predictor predictor, rig::RigSchema schema,
                                      std::optional<rig::Normalizer> normalizer = std::nullopt);

}  // namespace aislib::eval
