#pragma once
// Turning a window to face +X: how the LaFAN1 benchmark prepares its windows, for training.

#include <torch/types.h>

#include "aislib/rig/schema.h"

namespace aislib::rig {

/// The pose [N, D] turned about the world's up axis Y so that the root faces +X at frame `frame`
/// (clamped to the sequence): the root's local +Y axis, rotated by its rotation at that frame and
/// projected onto the XZ plane, is brought onto +X. The root's rotation and translation turn; other
/// controllers are local and stay. This is how the LaFAN1 benchmark prepares its windows
/// (eval/lafan1.h), so a model trained on such windows sees its test layout. Throws DataError when
/// the root controller has no rotation; a root facing straight up or down is left as it is.
torch::Tensor face_root_forward(const torch::Tensor& pose, const RigSchema& schema, int root_controller,
                                int64_t frame);

}  // namespace aislib::rig
