#pragma once
// What `ais infer`, `ais plot` and the Python module read: a BVH, a curve file (*.keys.json,
// whose keys are the animator's blocks) or a clip of a generated dataset folder, laid out on a
// checkpoint's rig, with its keyposes (docs/infer.md).

#include <optional>
#include <string>
#include <vector>

#include "aislib/infer/inbetween.h"
#include "aislib/io/bvh.h"
#include "aislib/io/curves.h"

namespace aislib::infer {

struct InputOptions {
  std::string clip;           ///< generated dataset folder: the clip's name (default: the first)
  std::vector<int64_t> keys;  ///< explicit keyposes (--keys)
  /// "" (default: the production keys of curve files and generated clips; BVH needs keys),
  /// "dba", "production", or a path to a key file (read_key_file).
  std::string keys_from;
  /// Curve input: controllers of the checkpoint's rig that the file does not animate take rest
  /// values instead of being an error.
  bool allow_missing = false;
};

struct Input {
  rig::Clip clip;                       ///< on the checkpoint's rig
  std::optional<io::BvhClip> bvh;       ///< the source BVH, for exact keypose rows
  std::optional<io::CurveClip> curves;  ///< the source curves, the template of .keys.json output
  std::vector<int64_t> keys;            ///< validated (validate_keys)
  std::string keys_source;              ///< "keys", "dba", "production" or the key file
};

/// Curves laid out on `schema`. Throws DataError "the rig does not match the checkpoint's schema:
/// extra controllers: ...; missing controllers: ..." naming every controller the file animates
/// that the rig lacks and (unless allow_missing) every rig controller the file does not animate.
rig::Clip curves_on_rig(const io::CurveClip& curves, const rig::RigSchema& schema,
                        bool allow_missing);

/// Reads `path` (.bvh, .keys.json, or a folder holding synthetic.json) for `model` and picks the
/// keyposes. Throws core::Error (kUsage) for a BVH without keys, DataError for bad keys or a rig
/// that does not match.
Input load_input(const std::string& path, const Inbetweener& model, const InputOptions& options);

/// The pose of a retake fix "FRAME=from_input|POSE_FILE": from_input takes the input clip's pose
/// at FRAME; a file (BVH or curves of the same rig) gives its frame FRAME when it is as long as
/// the input, else its first frame.
Fix parse_fix(const std::string& spec, const Input& input, const Inbetweener& model);

}  // namespace aislib::infer
