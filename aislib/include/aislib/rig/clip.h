#pragma once
// A clip in the rig representation: the dense pose sequence p_0..p_{N-1}, the discrete
// attributes, and (when the source has them) the production keyposes.

#include <torch/types.h>

#include <optional>
#include <string>
#include <vector>

#include "aislib/geometry/rotations.h"
#include "aislib/io/bvh.h"
#include "aislib/io/curves.h"
#include "aislib/rig/schema.h"

namespace aislib::rig {

/// The skeleton of a BVH clip, kept so that poses can be turned back into joint positions (FK)
/// and written back to BVH.
struct Skeleton {
  std::vector<std::string> joint_names;
  std::vector<int64_t> parents;
  torch::Tensor offsets;                     ///< [J, 3] float64, file units
  std::vector<geometry::EulerOrder> orders;  ///< per joint, from its channel order
  io::BvhClip header;                        ///< joints and channels of the source (no motion)
  int root_joint = 0;                        ///< joint that carries the root translation
};

struct Clip {
  std::string name;
  std::string source;  ///< file path
  double fps = 30;
  RigSchema schema;
  /// [N, D] float32, unnormalised: translations/scales in file units, rotations in 6D.
  torch::Tensor pose;
  /// [N, M] int64 discrete attribute values (M = schema.discrete_dim(), may be 0).
  torch::Tensor discrete;
  /// The production keypose schedule (animator's keys), sorted; empty when the source has none.
  std::vector<int64_t> production_keys;
  std::optional<Skeleton> skeleton;
  /// Controller whose translation is the character's absolute position (made relative to the
  /// first frame of every window); -1 when the rig has none.
  int root_controller = -1;

  int64_t num_frames() const { return pose.defined() ? pose.size(0) : 0; }
};

/// A BVH clip as a rig: one rotation controller per joint with rotation channels (named after the
/// joint, attribute "rotate"), plus a translation attribute "translate" on every joint that has
/// position channels. Throws DataError on NaN/Inf values or a zero-length clip.
Clip clip_from_bvh(const io::BvhClip& bvh, const std::string& source = "");

/// Back to BVH channels (degrees) in the skeleton's channel orders. Inverse of clip_from_bvh up to
/// Euler-angle equivalence; consecutive frames are kept continuous (no ±360° flips).
io::BvhClip clip_to_bvh(const Clip& clip);

/// A curve file as a rig: one controller per bone, with translation (location), rotation
/// (rotation_quaternion or rotation_euler, stored 6D) and scale attributes as the curves present.
/// Sampled at every integer frame of the frame range. production_keys = the file's key frames.
/// With `target`, the clip is laid out on that schema instead (curves it lacks take rest values:
/// location 0, identity rotation, scale 1, scalar 0); curves whose controller is not in `target`
/// are an error naming them. Bones map to controllers named after the bone.
Clip clip_from_curves(const io::CurveClip& curves, const RigSchema* target = nullptr);

/// The schema that covers every clip's controllers and attributes (controllers sorted by name).
RigSchema union_schema(const std::vector<RigSchema>& schemas);

/// Global joint positions [N, J, 3] of a skeleton clip (FK), float64.
torch::Tensor joint_positions(const Clip& clip);

/// The std floor of every attribute kind (docs/data.md, "Normalisation"): 1 % of the kind's own
/// scale. A slot whose training std is below its kind's floor counts as constant: on normalised
/// kinds its std becomes the floor (a controller that barely moves in training stays bounded when
/// it moves at test time), and models predict it by interpolation alone (constant_slots()).
struct StdFloors {
  /// Translations: this fraction of the rig's translation scale S, the largest training std of
  /// any translation slot (file units). When no translation moves (S below float resolution),
  /// S is the largest |value| of a translation slot (the rig's offsets), else 1 file unit.
  double translation = 1e-2;
  double rotation = 1e-2;  ///< 6D units (≈ radians for small angles); not normalised
  double scale = 1e-2;     ///< dimensionless (1 = rest size)
  double scalar = 1e-2;    ///< the property's own units; not normalised
};

/// Translation/scale normalisation by three times the training-set standard deviation (paper):
/// p'_d = (p_d - mean_d) / (3 std_d) on translation and scale slots; rotation and scalar slots
/// untouched. Mean subtraction is our choice (scales sit near 1, so dividing alone would not
/// centre them); std is floored per kind (StdFloors).
class Normalizer {
 public:
  Normalizer() = default;
  /// Fits on training poses [..., D]; callers make each window root-relative first (see
  /// make_root_relative), as the statistics are of what the network sees.
  static Normalizer fit(const std::vector<torch::Tensor>& training_poses, const RigSchema& schema,
                        const StdFloors& floors = {});
  torch::Tensor normalise(const torch::Tensor& pose) const;    ///< [..., D]
  torch::Tensor denormalise(const torch::Tensor& pose) const;  ///< [..., D]
  const torch::Tensor& mean() const { return mean_; }          ///< [D] float32, 0 on rotation slots
  const torch::Tensor& scale() const { return scale_; }  ///< [D] float32 = 3 std, 1 on rotations
  /// Slots constant in the training data (std below the kind's floor; a rotation counts only as
  /// a whole 6D block), increasing. Models predict them by interpolation alone
  /// (models::ModelOptions::interpolated).
  const std::vector<int64_t>& constant_slots() const { return constant_; }
  bool defined() const { return mean_.defined(); }

  nlohmann::json to_json() const;
  static Normalizer from_json(const nlohmann::json& j);
  void save(const std::string& path) const;
  static Normalizer load(const std::string& path);

 private:
  torch::Tensor mean_;
  torch::Tensor scale_;
  std::vector<int64_t> constant_;
};

/// Root translation relative to the first frame of the sequence: subtracts frame 0's value of the
/// root controller's translation slots from every frame. pose [N, D] or [B, N, D] (time = dim -2).
/// A root_controller of -1 (no root) returns the pose unchanged.
torch::Tensor make_root_relative(const torch::Tensor& pose, const RigSchema& schema,
                                 int root_controller);

/// Discrete attributes held constant from the last input keypose: out[t] = discrete[l(t)].
torch::Tensor hold_discrete(const torch::Tensor& discrete, const std::vector<int64_t>& keys);

}  // namespace aislib::rig
