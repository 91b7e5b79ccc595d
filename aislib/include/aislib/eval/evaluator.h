#pragma once
// Batched evaluation of a predictor (a model or a baseline) on keyframe-animation sequences:
// STL1 and NPSS in normalised pose space, as in the paper's tables. See docs/metrics.md.

#include <torch/types.h>

#include <cstdint>
#include <string>
#include <vector>

#include "aislib/eval/baselines.h"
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
  double npss = 0;  ///< over all (sequence, dimension), weighted by the ground truth's power
  double l1 = 0;    ///< mean over sequences of the per-frame L1 (for reference)
  int64_t sequences = 0;
  int64_t frames = 0;
  int64_t keyposes = 0;
};

/// Runs the predictor batch by batch under torch::NoGradGuard and scores its output on every
/// frame of every sequence. Throws DataError on sequences whose D differs from the schema's or
/// shorter than 2 frames, and when the predictor returns another shape than [B, N, D].
EvalScores evaluate_sequences(const std::vector<EvalSequence>& sequences,
                              const Predictor& predictor, const rig::RigSchema& schema,
                              const EvalOptions& options = {});

}  // namespace aislib::eval
