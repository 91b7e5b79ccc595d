#pragma once
// The Python-side model: the libtorch module with what a checkpoint needs to rebuild it.

#include <memory>
#include <nlohmann/json.hpp>
#include <optional>

#include "aislib/config/model_config.h"
#include "aislib/models/model.h"
#include "aislib/rig/clip.h"
#include "aislib/rig/schema.h"
#include "common.h"

namespace aislib::bindings {

struct PyModel {
  models::Model model{nullptr};
  config::ModelConfig config;
  rig::RigSchema schema;
  std::optional<rig::Normalizer> normalizer;
  nlohmann::json metadata;

  int64_t pose_dim() const { return schema.pose_dim(); }
};
using PyModelPtr = std::shared_ptr<PyModel>;

/// The C++ tensor as a torch.nn.Parameter: the very same tensor (same TensorImpl, so the same
/// storage and .grad), with its Python class set to torch.nn.Parameter. torch keeps the Python
/// object alive as long as the C++ tensor lives, so the class sticks.
py::object as_parameter(const at::Tensor& t);

}  // namespace aislib::bindings
