#include "aislib/geometry/kinematics.h"

#include <sstream>
#include <stdexcept>

#include "aislib/geometry/rotations.h"

namespace aislib::geometry {

using torch::Tensor;

namespace {

void check_parents(const std::vector<int64_t>& parents, int64_t num_joints) {
  if (static_cast<int64_t>(parents.size()) != num_joints) {
    std::ostringstream os;
    os << "forward_kinematics: " << parents.size() << " parents for " << num_joints << " joints";
    throw std::invalid_argument(os.str());
  }
  if (num_joints == 0) throw std::invalid_argument("forward_kinematics: skeleton has no joints");
  if (parents[0] != -1) {
    throw std::invalid_argument("forward_kinematics: parents[0] must be -1, got " +
                                std::to_string(parents[0]));
  }
  for (size_t j = 1; j < parents.size(); ++j) {
    if (parents[j] < 0 || parents[j] >= static_cast<int64_t>(j)) {
      throw std::invalid_argument("forward_kinematics: parents[" + std::to_string(j) +
                                  "] = " + std::to_string(parents[j]) + " must be in [0, " +
                                  std::to_string(j) + ")");
    }
  }
}

void check_last(const Tensor& t, int64_t n, int64_t min_dim, const char* what) {
  if (!t.defined() || !t.is_floating_point() || t.dim() < min_dim || t.size(-1) != n) {
    std::ostringstream os;
    os << "forward_kinematics: " << what << " must be a float tensor of shape [...";
    if (min_dim > 1) os << ", J";
    os << ", " << n << "]";
    if (t.defined()) os << ", got " << t.sizes() << " " << t.scalar_type();
    throw std::invalid_argument(os.str());
  }
}

}  // namespace

FkResult forward_kinematics(const Tensor& local_rotations, const Tensor& offsets,
                            const Tensor& root_positions, const std::vector<int64_t>& parents) {
  check_last(local_rotations, 4, 2, "local_rotations");
  check_last(offsets, 3, 2, "offsets");
  check_last(root_positions, 3, 1, "root_positions");
  const int64_t num_joints = local_rotations.size(-2);
  if (offsets.size(-2) != num_joints) {
    std::ostringstream os;
    os << "forward_kinematics: offsets " << offsets.sizes() << " do not match " << num_joints
       << " joints of local_rotations " << local_rotations.sizes();
    throw std::invalid_argument(os.str());
  }
  check_parents(parents, num_joints);

  // Common leading dims of the three inputs, so every joint's entries stack without broadcasting.
  auto lead = [](const Tensor& t, int64_t trailing) {
    return t.sizes().slice(0, t.dim() - trailing).vec();
  };
  auto batch = at::infer_size(at::infer_size(lead(local_rotations, 2), lead(offsets, 2)),
                              lead(root_positions, 1));
  auto with = [&batch](std::vector<int64_t> tail) {
    auto s = batch;
    s.insert(s.end(), tail.begin(), tail.end());
    return s;
  };
  auto local = local_rotations.expand(with({num_joints, 4}));

  std::vector<Tensor> rot(num_joints), pos(num_joints);
  rot[0] = local.select(-2, 0);
  pos[0] = root_positions.expand(with({3}));
  // parents[j] < j, so each parent is final before its children are visited.
  for (int64_t j = 1; j < num_joints; ++j) {
    const int64_t p = parents[j];
    rot[j] = quat_multiply(rot[p], local.select(-2, j));
    pos[j] = pos[p] + quat_rotate(rot[p], offsets.select(-2, j));
  }
  FkResult out;
  out.global_rotations = torch::stack(rot, -2);
  out.global_positions = torch::stack(pos, -2);
  return out;
}

}  // namespace aislib::geometry
