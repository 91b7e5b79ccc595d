#pragma once
// Batched evaluation of a predictor (a model or a baseline) on keyframe-animation sequences:
// STL1 and NPSS in normalised pose space, as in the paper's tables. See docs/metrics.md.

#include <torch/types.h>

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "aislib/eval/baselines.h"
#include "aislib/eval/lafan1.h"
#include "aislib/rig/clip.h"
#include "aislib/rig/schema.h"

namespace aislib::eval {

/// One evaluation sequence: its ground truth in normalised pose space (the space the predictor
/// works in) and its input keyposes.
struct EvalSequence {
  std::string name;
  torch::Tensor pose;         ///< [N, D]
  std::vector<int64_t> keys;  ///< sorted, within [0, N-1]; 0 and N-1 are added if missing
};

struct EvalOptions {
  int64_t batch_size = 32;  ///< sequences per batch (sorted by length to limit padding)
  /// torch intra-op threads for the evaluation; 0 = every core. Restored afterwards.
  int num_threads = 0;
};

struct EvalScores {
  double stl1 = 0;  ///< mean over sequences of the per-sequence STL1
  /// Each sequence's STL1, in the order of the sequences given (for paired comparisons).
  std::vector<double> stl1_per_sequence;
  double npss = 0;  ///< over all (sequence, dimension), weighted by the ground truth's power
  double l1 = 0;    ///< mean over sequences of the per-frame L1 (for reference)
  /// [D]: each pose slot's part of stl1 (eval::Stl1Parts, mean over sequences); sums to stl1.
  std::vector<double> stl1_by_dimension;
  int64_t sequences = 0;
  int64_t frames = 0;
  int64_t keyposes = 0;
};

/// One controller's part of an STL1.
struct ControllerStl1 {
  std::string controller;
  double stl1 = 0;   ///< the sum of its slots' parts
  double share = 0;  ///< stl1 / the sum over controllers (STL1 up to rounding); 0 when that is 0
};

/// Every controller with continuous slots, the largest part first (ties in schema order), so that
/// one runaway controller is visible beside the aggregate. Throws std::invalid_argument when
/// scores.stl1_by_dimension does not have the schema's D values.
std::vector<ControllerStl1> stl1_by_controller(const EvalScores& scores,
                                               const rig::RigSchema& schema);

/// Runs the predictor batch by batch under torch::NoGradGuard and scores its output on every
/// frame of every sequence. Throws DataError on sequences whose D differs from the schema's or
/// shorter than 2 frames, and when the predictor returns another shape than [B, N, D].
EvalScores evaluate_sequences(const std::vector<EvalSequence>& sequences,
                              const Predictor& predictor, const rig::RigSchema& schema,
                              const EvalOptions& options = {});

/// What is evaluated: a baseline, or a model rebuilt from its checkpoint, which brings the rig it
/// was trained on and its normalisation statistics.
struct EvalSubject {
  std::string label;                     ///< "baseline:NAME" or the checkpoint's file name
  std::string baseline;                  ///< the baseline's name as given, empty for a checkpoint
  Predictor predictor;                   ///< a model runs in eval mode under torch::NoGradGuard
  std::optional<rig::RigSchema> schema;  ///< a checkpoint's rig
  std::optional<rig::Normalizer> normalizer;  ///< a checkpoint's statistics, when it has them
};

/// "baseline:NAME" (make_baseline; an unknown name throws std::invalid_argument listing the known
/// ones) or the path of a checkpoint (models::load_checkpoint; throws its CheckpointError/IoError).
EvalSubject make_subject(const std::string& spec);

/// The subject on LaFAN1: baseline:zero_velocity (or step) and baseline:slerp are the benchmark's
/// own Zero-V and Interp; other baselines and models run in pose space (lafan1_from_predictor),
/// a model in its own rig and with its normaliser.
Lafan1Predictor lafan1_predictor(const EvalSubject& subject, const Lafan1Skeleton& skeleton);

}  // namespace aislib::eval
