#pragma once
// Test helpers for curve files with object-level F-curves and for `ais` runs whose output a test
// reads. Torch-free, so torch-free tests (test_curves.cpp) can use them too.
#include <string>
#include <vector>

#include "aislib/io/curves.h"

namespace aislib::testing {

/// Runs the `ais` binary built beside the tests with `args`, stdout and stderr together in
/// `output`; returns its exit code (128 + the signal when one killed it).
int run_ais_captured(const std::vector<std::string>& args, std::string& output);

/// A Blender action that animates the armature object and its bones, as the exporter writes it:
/// object-level location, rotation_euler (or rotation_quaternion) and scale curves in the group
/// "Object Transforms", and bone curves (Hips location + rotation_quaternion, Spine
/// rotation_euler). BEZIER keys with flat handles at frames 0, 6, 13, 21 and frames - 1 of
/// [0, frames - 1]; `phase` shifts every value.
io::CurveClip object_action(const std::string& name, int frames, double phase, bool object_euler);

}  // namespace aislib::testing
