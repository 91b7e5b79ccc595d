#include "aislib/models/citl.h"

#include <torch/nn/functional/activation.h>
#include <torch/nn/functional/dropout.h>

#include <stdexcept>

#include "aislib/models/transformer_encoder.h"

namespace aislib::models {
namespace {

constexpr int64_t kQueryTimeFeatures = 64;  // sinusoids of the frame index feeding the queries

torch::Tensor drop(const torch::Tensor& x, double p, bool training) {
  return torch::nn::functional::dropout(
      x, torch::nn::functional::DropoutFuncOptions().p(p).training(training));
}

/// x + conv(x) along time, x [B, N, W]. Frames past a sequence's length are zeroed first, so the
/// padding never leaks into the last valid frames.
torch::Tensor temporal_conv(torch::nn::Conv1d conv, const torch::Tensor& x,
                            const torch::Tensor& valid) {
  auto masked = torch::where(valid.unsqueeze(2), x, torch::zeros_like(x));
  return masked + conv->forward(masked.transpose(1, 2)).transpose(1, 2);
}

}  // namespace

CitlLayerImpl::CitlLayerImpl(const CitlOptions& o, bool cross) : dropout_(o.dropout()) {
  const auto attention = AttentionOptions(o.width(), o.heads()).dropout(o.dropout());
  norm_self = register_module("norm_self", RmsNorm(o.width()));
  self_attention = register_module("self_attention", Attention(attention));
  if (cross) {
    norm_cross = register_module("norm_cross", RmsNorm(o.width()));
    cross_attention = register_module("cross_attention", Attention(attention));
  }
  norm_ff = register_module("norm_ff", RmsNorm(o.width()));
  ff1 = register_module("ff1", torch::nn::Linear(o.width(), o.feedforward()));
  ff2 = register_module("ff2", torch::nn::Linear(o.feedforward(), o.width()));
}

torch::Tensor CitlLayerImpl::forward(const torch::Tensor& x, const torch::Tensor& self_mask,
                                     const torch::Tensor& bias, const torch::Tensor& memory,
                                     const torch::Tensor& memory_mask) {
  auto y = norm_self->forward(x);
  auto out = x + drop(self_attention->forward(y, y, self_mask, bias), dropout_, is_training());
  if (cross_attention) {
    out = out + drop(cross_attention->forward(norm_cross->forward(out), memory, memory_mask, bias),
                     dropout_, is_training());
  }
  auto ff = ff2->forward(drop(torch::nn::functional::gelu(ff1->forward(norm_ff->forward(out))),
                              dropout_, is_training()));
  return out + drop(ff, dropout_, is_training());
}

CitlImpl::CitlImpl(const CitlOptions& options_) : options(options_) {
  if (options.width() % options.heads() != 0) {
    throw std::invalid_argument("Citl: width " + std::to_string(options.width()) +
                                " is not divisible by heads " + std::to_string(options.heads()));
  }
  const int64_t d = options.input_dim() - 1, w = options.width();
  const int64_t offsets = 2 * options.max_distance() + 1;
  keyframe_input_ = register_module("keyframe_input", torch::nn::Linear(d, w));
  query_input_ = register_module("query_input", torch::nn::Linear(kQueryTimeFeatures, w));
  encoder_bias_ = register_parameter("encoder_bias", torch::zeros({options.heads(), offsets}));
  generator_bias_ = register_parameter("generator_bias", torch::zeros({options.heads(), offsets}));
  decoder_bias_ = register_parameter("decoder_bias", torch::zeros({options.heads(), offsets}));
  encoder_ = register_module("keyframe_encoder", torch::nn::ModuleList());
  generator_ = register_module("generator", torch::nn::ModuleList());
  decoder_ = register_module("decoder", torch::nn::ModuleList());
  for (int64_t i = 0; i < options.encoder_layers(); ++i) {
    encoder_->push_back(CitlLayer(options, false));
  }
  for (int64_t i = 0; i < options.generator_layers(); ++i) {
    generator_->push_back(CitlLayer(options, true));
  }
  for (int64_t i = 0; i < options.decoder_layers(); ++i) {
    decoder_->push_back(CitlLayer(options, false));
  }
  final_norm_ = register_module("final_norm", RmsNorm(w));
  if (options.decoder_conv() % 2 == 0 && options.decoder_conv() != 0) {
    throw std::invalid_argument("Citl: decoder_conv must be 0 or odd, got " +
                                std::to_string(options.decoder_conv()));
  }
  if (options.decoder_conv() > 0) {
    const auto conv =
        torch::nn::Conv1dOptions(w, w, options.decoder_conv()).padding(options.decoder_conv() / 2);
    decoder_conv_in_ = register_module("decoder_conv_in", torch::nn::Conv1d(conv));
    decoder_conv_out_ = register_module("decoder_conv_out", torch::nn::Conv1d(conv));
  }
}

torch::Tensor CitlImpl::relative_bias(const torch::Tensor& table, int64_t n) const {
  auto t = torch::arange(n, torch::TensorOptions().dtype(torch::kLong).device(table.device()));
  const int64_t m = options.max_distance();
  auto offset = (t.unsqueeze(0) - t.unsqueeze(1)).clamp(-m, m) + m;  // [N, N]: key j - query i
  return table.index_select(1, offset.flatten()).view({options.heads(), n, n});
}

torch::Tensor CitlImpl::forward(const torch::Tensor& s0, const torch::Tensor& lengths) {
  if (s0.dim() != 3 || s0.size(2) != options.input_dim()) {
    throw std::invalid_argument("Citl: expected S0 [B, N, " + std::to_string(options.input_dim()) +
                                "], got " + c10::str(s0.sizes()));
  }
  const int64_t b = s0.size(0), n = s0.size(1), d = options.input_dim() - 1;
  const auto m = frame_masks(s0, lengths);
  // 1. Keyframe tokens (only key frames are ever attended to).
  auto keys = keyframe_input_->forward(s0.narrow(2, 0, d));
  const auto encoder_bias = relative_bias(encoder_bias_, n);
  for (const auto& layer : *encoder_) {
    keys = layer->as<CitlLayer>()->forward(keys, m.keymask, encoder_bias);
  }
  // 2. One query per frame from its time index, attending to the keyframe tokens.
  auto time = sinusoidal_positions(n, kQueryTimeFeatures, s0.options())
                  .unsqueeze(0)
                  .expand({b, n, kQueryTimeFeatures});
  auto tokens = query_input_->forward(time);
  const auto generator_bias = relative_bias(generator_bias_, n);
  for (const auto& layer : *generator_) {
    tokens = layer->as<CitlLayer>()->forward(tokens, m.valid, generator_bias, keys, m.keymask);
  }
  // 3. Keyframe tokens in place at key frames, generated tokens elsewhere, decoded together.
  auto x = torch::where(m.keymask.unsqueeze(2), keys, tokens);
  if (decoder_conv_in_) x = temporal_conv(decoder_conv_in_, x, m.valid);
  const auto decoder_bias = relative_bias(decoder_bias_, n);
  for (const auto& layer : *decoder_) {
    x = layer->as<CitlLayer>()->forward(x, m.valid, decoder_bias);
  }
  if (decoder_conv_out_) x = temporal_conv(decoder_conv_out_, x, m.valid);
  x = final_norm_->forward(x);
  return torch::where(m.valid.unsqueeze(2), x, torch::zeros_like(x));
}

void CitlImpl::pretty_print(std::ostream& stream) const {
  stream << "Citl(input=" << options.input_dim() << ", width=" << options.width()
         << ", heads=" << options.heads() << ", layers=" << options.encoder_layers() << "+"
         << options.generator_layers() << "+" << options.decoder_layers()
         << ", feedforward=" << options.feedforward() << ", dropout=" << options.dropout()
         << ", max_distance=" << options.max_distance()
         << ", decoder_conv=" << options.decoder_conv() << ")";
}

}  // namespace aislib::models
