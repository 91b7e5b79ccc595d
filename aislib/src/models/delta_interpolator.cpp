#include "aislib/models/delta_interpolator.h"

#include <torch/nn/functional/dropout.h>
#include <torch/nn/modules/activation.h>
#include <torch/nn/modules/container/sequential.h>
#include <torch/nn/modules/dropout.h>
#include <torch/nn/modules/normalization.h>

#include <stdexcept>

#include "aislib/models/attention.h"
#include "aislib/models/transformer_encoder.h"

namespace aislib::models {

DeltaInterpolatorImpl::DeltaInterpolatorImpl(const DeltaInterpolatorOptions& options_)
    : options(options_) {
  if (options.width() % options.heads() != 0) {
    throw std::invalid_argument("DeltaInterpolator: width " + std::to_string(options.width()) +
                                " is not divisible by heads " + std::to_string(options.heads()));
  }
  if (options.embedding_dim() % 2 != 0) {
    throw std::invalid_argument("DeltaInterpolator: embedding_dim must be even");
  }
  const int64_t d = options.input_dim() - 1, e = options.embedding_dim(), w = options.width();
  frame_index_ = register_module("frame_index", torch::nn::Embedding(options.table_size(), e));
  gap_length_ = register_module("gap_length", torch::nn::Embedding(options.table_size(), e));
  input_ = register_module("input", torch::nn::Linear(d + 3 * e, w));
  attention_ = register_module("attention", torch::nn::ModuleList());
  mlp_ = register_module("mlp", torch::nn::ModuleList());
  norm1_ = register_module("norm1", torch::nn::ModuleList());
  norm2_ = register_module("norm2", torch::nn::ModuleList());
  for (int64_t i = 0; i < options.blocks(); ++i) {
    attention_->push_back(
        Attention(AttentionOptions(w, options.heads()).dropout(options.dropout())));
    torch::nn::Sequential mlp;
    for (int64_t j = 0; j < options.mlp_layers(); ++j) {
      mlp->push_back(torch::nn::Linear(w, w));
      if (j + 1 < options.mlp_layers()) {
        mlp->push_back(torch::nn::LeakyReLU());
        mlp->push_back(torch::nn::Dropout(options.dropout()));
      }
    }
    mlp_->push_back(mlp);
    norm1_->push_back(torch::nn::LayerNorm(torch::nn::LayerNormOptions({w})));
    norm2_->push_back(torch::nn::LayerNorm(torch::nn::LayerNormOptions({w})));
  }
}

torch::Tensor DeltaInterpolatorImpl::forward(const torch::Tensor& s0,
                                             const torch::Tensor& lengths) {
  if (s0.dim() != 3 || s0.size(2) != options.input_dim()) {
    throw std::invalid_argument("DeltaInterpolator: expected S0 [B, N, " +
                                std::to_string(options.input_dim()) + "], got " +
                                c10::str(s0.sizes()));
  }
  const int64_t b = s0.size(0), n = s0.size(1), d = options.input_dim() - 1;
  const auto m = frame_masks(s0, lengths);
  const auto key3 = m.keymask.unsqueeze(2);
  // Context: the keyposes relative to the sequence's last keypose (frame length-1).
  auto pose = s0.narrow(2, 0, d);
  auto last = (lengths.to(torch::kLong).to(s0.device()) - 1).view({b, 1, 1}).expand({b, 1, d});
  auto reference = pose.gather(1, last);
  auto context = torch::where(key3, pose - reference, torch::zeros_like(pose));
  // Targets: frame index inside the gap (t - l(t)) and gap length (r(t) - l(t)); 0 on keys.
  auto t = torch::arange(n, m.prev_index.options()).unsqueeze(0).expand({b, n});
  const int64_t top = options.table_size() - 1;
  auto index = torch::where(m.keymask, torch::zeros_like(t), (t - m.prev_index).clamp(0, top));
  auto gap =
      torch::where(m.keymask, torch::zeros_like(t), (m.next_index - m.prev_index).clamp(0, top));
  // Absolute time as sinusoids, so that attention can find the keyposes around each target.
  auto time = sinusoidal_positions(n, options.embedding_dim(), s0.options())
                  .unsqueeze(0)
                  .expand({b, n, options.embedding_dim()});
  auto x = input_->forward(
      torch::cat({context, frame_index_->forward(index), gap_length_->forward(gap), time}, 2));
  for (int64_t i = 0; i < options.blocks(); ++i) {
    // Context and targets attend to the context tokens, with the same weights.
    auto a = attention_[i]->as<Attention>()->forward(x, x, m.keymask);
    x = norm1_[i]->as<torch::nn::LayerNorm>()->forward(x + a);
    x = norm2_[i]->as<torch::nn::LayerNorm>()->forward(
        x + mlp_[i]->as<torch::nn::Sequential>()->forward(x));
  }
  return torch::where(m.valid.unsqueeze(2), x, torch::zeros_like(x));
}

void DeltaInterpolatorImpl::pretty_print(std::ostream& stream) const {
  stream << "DeltaInterpolator(input=" << options.input_dim() << ", width=" << options.width()
         << ", blocks=" << options.blocks() << ", heads=" << options.heads()
         << ", mlp_layers=" << options.mlp_layers() << ", dropout=" << options.dropout()
         << ", embedding_dim=" << options.embedding_dim() << ", table_size=" << options.table_size()
         << ")";
}

}  // namespace aislib::models
