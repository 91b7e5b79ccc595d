#include "aislib/models/attention.h"

#include <torch/nn/functional/dropout.h>

#include <cmath>
#include <limits>
#include <stdexcept>

namespace aislib::models {

FrameMasks frame_masks(const torch::Tensor& s0, const torch::Tensor& lengths) {
  const int64_t n = s0.size(1), d = s0.size(2) - 1;
  FrameMasks m;
  auto t = torch::arange(n, torch::TensorOptions().dtype(torch::kLong).device(s0.device()));
  auto len = lengths.to(s0.device()).to(torch::kLong).unsqueeze(1);  // [B, 1]
  m.valid = t.unsqueeze(0) < len;
  m.keymask = m.valid & (s0.select(2, d) < 0.5);
  auto tt = t.unsqueeze(0).expand_as(m.valid);
  auto last = (len - 1).expand_as(m.valid);
  // l(t): running maximum of the key frame indices; r(t): running minimum from the end.
  auto prev = std::get<0>(torch::where(m.keymask, tt, torch::full_like(tt, -1)).cummax(1));
  auto next = std::get<0>(torch::where(m.keymask, tt, torch::full_like(tt, n)).flip({1}).cummin(1))
                  .flip({1});
  m.prev_index = torch::where(m.valid, prev.clamp_min(0), last);
  m.next_index = torch::where(m.valid, torch::minimum(next, last), last);
  return m;
}

AttentionImpl::AttentionImpl(const AttentionOptions& options_) : options(options_) {
  if (options.width() % options.heads() != 0) {
    throw std::invalid_argument("Attention: width " + std::to_string(options.width()) +
                                " is not divisible by heads " + std::to_string(options.heads()));
  }
  q = register_module("q", torch::nn::Linear(options.width(), options.width()));
  k = register_module("k", torch::nn::Linear(options.width(), options.width()));
  v = register_module("v", torch::nn::Linear(options.width(), options.width()));
  out = register_module("out", torch::nn::Linear(options.width(), options.width()));
}

torch::Tensor AttentionImpl::forward(const torch::Tensor& query, const torch::Tensor& context,
                                     const torch::Tensor& key_mask, const torch::Tensor& bias) {
  const int64_t b = query.size(0), l = query.size(1), s = context.size(1);
  const int64_t h = options.heads(), dh = options.width() / h;
  auto split = [&](const torch::Tensor& x, int64_t len) {
    return x.view({b, len, h, dh}).transpose(1, 2);  // [B, heads, len, dh]
  };
  auto qh = split(q->forward(query), l), kh = split(k->forward(context), s),
       vh = split(v->forward(context), s);
  auto scores = torch::matmul(qh, kh.transpose(-2, -1)) / std::sqrt(static_cast<double>(dh));
  if (bias.defined()) scores = scores + bias;
  scores =
      scores.masked_fill(~key_mask.view({b, 1, 1, s}), -std::numeric_limits<float>::infinity());
  auto weights = torch::softmax(scores, -1);
  weights = torch::nn::functional::dropout(
      weights,
      torch::nn::functional::DropoutFuncOptions().p(options.dropout()).training(is_training()));
  auto y = torch::matmul(weights, vh).transpose(1, 2).reshape({b, l, options.width()});
  return out->forward(y);
}

RmsNormImpl::RmsNormImpl(int64_t width, double eps_) : eps(eps_) {
  gain = register_parameter("gain", torch::ones({width}));
}

torch::Tensor RmsNormImpl::forward(const torch::Tensor& x) {
  return x * torch::rsqrt(x.pow(2).mean(-1, /*keepdim=*/true) + eps) * gain;
}

}  // namespace aislib::models
