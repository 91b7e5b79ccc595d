#pragma once
// How Blender F-curve data paths map to rig controllers, both ways (docs/io_curves.md).
// Torch-free. rig::clip_from_curves reads with these rules, infer::result_to_curves writes with
// them.

#include <string>

#include "aislib/rig/schema.h"

namespace aislib::rig {

/// The controller of the armature object's own transform: object-level F-curves (data paths
/// location, rotation_quaternion, rotation_euler, scale, ["PROP"]). Its name holds a double
/// quote, which no bone name read from a data path can hold (Blender writes a quote in a bone
/// name as \", which the reader refuses), so it never clashes with a bone.
inline constexpr char kObjectController[] = "\"object\"";

/// The F-curve data path of a controller's property: pose.bones["NAME"].PROP for a bone, PROP for
/// kObjectController; custom properties pose.bones["NAME"]["PROP"] and ["PROP"].
std::string curve_data_path(const std::string& controller, const std::string& property,
                            bool custom = false);

/// The root of a curve rig (Clip::root_controller of clip_from_curves): kObjectController when
/// it has a translation (the object's location places the whole rig), else a controller named
/// "root" (any case) with a translation, else the first controller with one; -1 when none
/// translates.
int default_root_controller(const RigSchema& schema);

}  // namespace aislib::rig
