#pragma once
// The controller schema of a rig and the layout of the flat pose vector p ∈ R^D. Torch-free.
//
// A rig is a list of named controllers; each controller has attributes. Continuous attributes
// occupy consecutive slots of p in schema order: translation 3, rotation 6 (6D, Zhou et al.),
// scale 3, scalar 1. Discrete attributes (FK/IK switches, selectors) are not part of p: they are
// carried in a separate integer-valued vector and held from the last input keypose.

#include <cstdint>
#include <nlohmann/json_fwd.hpp>
#include <string>
#include <vector>

namespace aislib::rig {

enum class AttributeKind { kTranslation, kRotation, kScale, kScalar, kDiscrete };

/// Number of slots in p: 3, 6, 3, 1, and 0 for discrete attributes.
int attribute_width(AttributeKind kind);
const char* to_string(AttributeKind kind);
/// Parses "translation|rotation|scale|scalar|discrete".
AttributeKind parse_attribute_kind(const std::string& name);

struct Attribute {
  std::string name;  ///< e.g. "translate", "rotate", "ik_blend"
  AttributeKind kind = AttributeKind::kRotation;
  /// Discrete only: the number of states (values are 0 .. num_states-1).
  int num_states = 0;
};

struct Controller {
  std::string name;
  std::vector<Attribute> attributes;
};

/// Where one continuous attribute lives in p.
struct PoseSlice {
  int controller = 0;
  int attribute = 0;
  int offset = 0;  ///< first slot in p
  int width = 0;   ///< 3, 6, 3 or 1
  AttributeKind kind = AttributeKind::kRotation;
};

/// Where one discrete attribute lives in the discrete vector.
struct DiscreteSlot {
  int controller = 0;
  int attribute = 0;
  int index = 0;
};

/// Empty when `slots` are increasing slot indices of [0, pose_dim); otherwise what is wrong, e.g.
/// "slots must be increasing slots of [0, 12), got 12 at 0".
std::string slot_list_problem(const std::vector<int64_t>& slots, int64_t pose_dim);

class RigSchema {
 public:
  RigSchema() = default;
  explicit RigSchema(std::vector<Controller> controllers);

  /// Appends a controller; throws std::invalid_argument on a duplicate controller name.
  void add_controller(Controller controller);

  const std::vector<Controller>& controllers() const { return controllers_; }
  /// D, the continuous pose dimension.
  int pose_dim() const { return pose_dim_; }
  /// Number of discrete attributes.
  int discrete_dim() const { return static_cast<int>(discrete_.size()); }
  const std::vector<PoseSlice>& slices() const { return slices_; }
  const std::vector<DiscreteSlot>& discrete_slots() const { return discrete_; }

  /// First slot of every 6D rotation block, in order.
  std::vector<int> rotation_offsets() const;
  /// Per slot of p: true where the slot belongs to a 6D rotation block.
  std::vector<bool> rotation_mask() const;
  /// Per slot of p: true for translation and scale slots (normalised by 3 sigma).
  std::vector<bool> normalised_mask() const;
  /// Human-readable name of every slot, e.g. "Hips.rotate[2]".
  std::vector<std::string> dimension_names() const;
  /// The attributes that `slots` (slot indices of p, any order) fall in, in schema order:
  /// "Prop.translate" when every slot of the attribute is listed, "Prop.translate[0,2]" otherwise.
  std::vector<std::string> attribute_names(const std::vector<int64_t>& slots) const;

  /// The slice of (controller, attribute), or throws std::out_of_range naming both.
  const PoseSlice& slice(const std::string& controller, const std::string& attribute) const;
  int find_controller(const std::string& name) const;  ///< -1 if absent

  /// Human-readable difference with another schema ("missing controllers: ...; extra: ...");
  /// empty when equal.
  std::string difference(const RigSchema& other) const;
  bool operator==(const RigSchema& other) const { return difference(other).empty(); }

  nlohmann::json to_json() const;
  static RigSchema from_json(const nlohmann::json& j);

 private:
  void rebuild_layout();
  std::vector<Controller> controllers_;
  std::vector<PoseSlice> slices_;
  std::vector<DiscreteSlot> discrete_;
  int pose_dim_ = 0;
};

}  // namespace aislib::rig
