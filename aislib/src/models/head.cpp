#include "aislib/models/head.h"

#include <stdexcept>

#include "aislib/rig/keypose_spline.h"

namespace aislib::models {

PoseLayout PoseLayout::from_schema(const rig::RigSchema& schema) {
  PoseLayout layout;
  layout.pose_dim = schema.pose_dim();
  for (int offset : schema.rotation_offsets()) layout.rotation_offsets.push_back(offset);
  layout.validate();
  return layout;
}

void PoseLayout::validate() const {
  if (pose_dim < 1) throw std::invalid_argument("pose layout: D must be >= 1");
  int64_t end = 0;
  for (int64_t offset : rotation_offsets) {
    if (offset < end || offset + 6 > pose_dim) {
      throw std::invalid_argument("pose layout: 6D block at " + std::to_string(offset) +
                                  " overlaps the previous one or leaves [0, " +
                                  std::to_string(pose_dim) + ")");
    }
    end = offset + 6;
  }
}

MlpOptions head_mlp_options(const HeadOptions& options) {
  return MlpOptions(options.hidden_dim(), options.layout().pose_dim)
      .depth(options.mlp_depth())
      .width(options.mlp_width())
      .activation(options.mlp_activation())
      .dropout(options.mlp_dropout());
}

void print_head(std::ostream& stream, const std::string& name, const HeadOptions& options) {
  stream << name << "(H=" << options.hidden_dim() << ", D=" << options.layout().pose_dim << " with "
         << options.layout().rotation_offsets.size()
         << " 6D blocks, mlp: depth=" << options.mlp_depth() << ", width=" << options.mlp_width()
         << ", activation=" << options.mlp_activation() << ", dropout=" << options.mlp_dropout()
         << (options.interpolation_prior() ? ", interpolation_prior" : "")
         << (options.residual_synthesis() ? ", residual_synthesis" : "")
         << (options.spline_interpolation()
                 ? ", interpolation=" + rig::spline_name(options.spline_tangents())
                 : std::string())
         << (options.spline_gate() ? ", spline_gate" : "") << ")";
}

torch::Tensor interpolation_prior_logits(const rig::MaskedBatch& batch, torch::ScalarType type) {
  const auto w = batch.w.to(type).clamp(1e-4, 1.0 - 1e-4).unsqueeze(-1);
  return torch::log(w / (1.0 - w));
}

void zero_last_layer(Mlp& mlp, double bias) {
  torch::NoGradGuard no_grad;
  auto last = mlp->layer(mlp->num_layers() - 1);
  last->weight.zero_();
  last->bias.fill_(bias);
}

torch::Tensor lerp_keyposes(const torch::Tensor& p_prev, const torch::Tensor& p_next,
                            const torch::Tensor& a) {
  return p_prev + a * (p_next - p_prev);
}

torch::Tensor interpolation_path(const rig::MaskedBatch& batch, const torch::Tensor& alpha,
                                 const HeadOptions& options, const torch::Tensor& gamma) {
  auto path = lerp_keyposes(batch.p_prev, batch.p_next, alpha);
  if (!options.spline_interpolation()) return path;
  torch::Tensor offset;
  {
    // A fixed offset from the keyposes alone: no gradient flows into it.
    torch::NoGradGuard no_grad;
    const auto w = batch.w.to(batch.p_prev.scalar_type()).unsqueeze(-1);
    offset = rig::keypose_spline(batch, {options.spline_tangents()}) -
             lerp_keyposes(batch.p_prev, batch.p_next, w);
  }
  offset = offset.to(path.scalar_type());
  return gamma.defined() ? path + gamma * offset : path + offset;
}

}  // namespace aislib::models
