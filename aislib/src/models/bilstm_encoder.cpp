#include "aislib/models/bilstm_encoder.h"

#include <ATen/Parallel.h>
#include <torch/autograd.h>
#include <torch/nn/functional/dropout.h>

#include <stdexcept>

namespace aislib::models {
namespace {

using torch::Tensor;
using torch::autograd::AutogradContext;
using torch::autograd::variable_list;

// [B, N] gather index that reverses every sequence within its length (padding stays).
Tensor reversal_index(int64_t n, const Tensor& lengths, const torch::Device& device) {
  auto t = torch::arange(n, torch::TensorOptions().dtype(torch::kLong).device(device)).unsqueeze(0);
  auto len = lengths.to(torch::kLong).to(device).unsqueeze(1);
  return torch::where(t < len, len - 1 - t, t);
}

// x [B, N, F] with frames permuted by index [B, N] (the reversal is its own inverse).
Tensor permute_frames(const Tensor& x, const Tensor& index) {
  return x.gather(1, index.unsqueeze(2).expand_as(x));
}

// One step of direction d's recurrence (torch's LSTM cell, gate order i, f, g, o):
//   a = P_t + h_{t-1} W_hh^T;  i, f, o = sigmoid, g = tanh;  c_t = f c_{t-1} + i g;
//   h_t = o tanh(c_t).  gates[t] holds the activated gates afterwards (kept for backward).
inline void cell_forward(const Tensor& gates_t, const Tensor& h_prev, const Tensor& w_hh_t,
                         const Tensor& c_prev, Tensor c_t, Tensor tanh_c_t, Tensor h_t,
                         int64_t hidden) {
  gates_t.addmm_(h_prev, w_hh_t);
  gates_t.narrow(1, 0, 2 * hidden).sigmoid_();
  gates_t.narrow(1, 3 * hidden, hidden).sigmoid_();
  gates_t.narrow(1, 2 * hidden, hidden).tanh_();
  at::mul_out(c_t, gates_t.narrow(1, hidden, hidden), c_prev);
  c_t.addcmul_(gates_t.narrow(1, 0, hidden), gates_t.narrow(1, 2 * hidden, hidden));
  at::tanh_out(tanh_c_t, c_t);
  at::mul_out(h_t, gates_t.narrow(1, 3 * hidden, hidden), tanh_c_t);
}

// The BPTT of one step (elementwise part), in a plain loop the compiler vectorises:
// from dh (output grad + recurrent grad) and dc, the pre-activation gate grads and dc_{t-1}.
inline void cell_backward(const float* gates, const float* tanh_c, const float* c_prev,
                          const float* dh_out, const float* dh_rec, float* dc, float* dgates,
                          int64_t batch, int64_t hidden) {
  for (int64_t b = 0; b < batch; ++b) {
    const float* g = gates + b * 4 * hidden;
    float* dg = dgates + b * 4 * hidden;
    const float* tc = tanh_c + b * hidden;
    const float* cp = c_prev + b * hidden;
    const float* dho = dh_out + b * hidden;
    const float* dhr = dh_rec + b * hidden;
    float* dcb = dc + b * hidden;
    for (int64_t j = 0; j < hidden; ++j) {
      const float i = g[j], f = g[hidden + j], gg = g[2 * hidden + j], o = g[3 * hidden + j];
      const float dh = dho[j] + dhr[j];
      const float t = tc[j];
      const float dct = dcb[j] + dh * o * (1.0f - t * t);
      dg[j] = dct * gg * i * (1.0f - i);
      dg[hidden + j] = dct * cp[j] * f * (1.0f - f);
      dg[2 * hidden + j] = dct * i * (1.0f - gg * gg);
      dg[3 * hidden + j] = dh * t * o * (1.0f - o);
      dcb[j] = dct * f;
    }
  }
}

// Runs fn(d) for both directions: on two threads when torch has them (each direction keeps its
// recurrent weights in its own core's cache), else one after the other.
template <typename F>
void for_both_directions(F&& fn) {
  if (at::get_num_threads() >= 2 && !at::in_parallel_region()) {
    at::parallel_for(0, 2, 1, [&](int64_t begin, int64_t end) {
      for (int64_t d = begin; d < end; ++d) fn(d);
    });
  } else {
    fn(0);
    fn(1);
  }
}

/// One bidirectional layer with a hand-written backward pass: both directions' input projections
/// for all frames in one GEMM, the two recurrences side by side, and the weight gradients as one
/// GEMM per weight over all frames. Numerically torch's LSTM cell, step for step.
class BiLstmLayerFunction : public torch::autograd::Function<BiLstmLayerFunction> {
 public:
  // x [B, N, I]; index [B, N] (reversal); per direction: w_ih [4H, I], w_hh [4H, H], b_ih, b_hh.
  static variable_list forward(AutogradContext* ctx, Tensor x, Tensor index, Tensor w_ih_f,
                               Tensor w_hh_f, Tensor b_ih_f, Tensor b_hh_f, Tensor w_ih_b,
                               Tensor w_hh_b, Tensor b_ih_b, Tensor b_hh_b) {
    const int64_t B = x.size(0), N = x.size(1), I = x.size(2), H = w_hh_f.size(1);
    x = x.contiguous();
    auto w_ih = torch::cat({w_ih_f, w_ih_b}, 0);                    // [8H, I]
    auto bias = torch::cat({b_ih_f + b_hh_f, b_ih_b + b_hh_b}, 0);  // [8H]
    auto proj = torch::addmm(bias, x.view({B * N, I}), w_ih.t()).view({B, N, 8 * H});
    // gates [2, N, B, 4H]: direction-major, so each direction's frames are one matrix.
    auto gates = torch::empty({2, N, B, 4 * H}, x.options());
    gates[0].copy_(proj.narrow(2, 0, 4 * H).transpose(0, 1));
    gates[1].copy_(permute_frames(proj.narrow(2, 4 * H, 4 * H), index).transpose(0, 1));
    proj = Tensor();
    auto w_hh_t = torch::stack({w_hh_f.t(), w_hh_b.t()}).contiguous();  // [2, H, 4H]
    auto h = torch::zeros({2, N + 1, B, H}, x.options());               // h[:, 0] = h_{-1} = 0
    auto c = torch::zeros({2, N + 1, B, H}, x.options());
    auto tanh_c = torch::empty({2, N, B, H}, x.options());
    for_both_directions([&](int64_t d) {
      auto g = gates[d], hd = h[d], cd = c[d], td = tanh_c[d], w = w_hh_t[d];
      for (int64_t t = 0; t < N; ++t) {
        cell_forward(g[t], hd[t], w, cd[t], cd[t + 1], td[t], hd[t + 1], H);
      }
    });
    auto out_f = h[0].narrow(0, 1, N).transpose(0, 1);                         // [B, N, H]
    auto out_b = permute_frames(h[1].narrow(0, 1, N).transpose(0, 1), index);  // [B, N, H]
    auto y = torch::cat({out_f, out_b}, 2);
    ctx->save_for_backward({x, index, w_ih, w_hh_t, gates, h, c, tanh_c});
    return {y};
  }

  static variable_list backward(AutogradContext* ctx, variable_list grad_outputs) {
    auto saved = ctx->get_saved_variables();
    const auto &x = saved[0], &index = saved[1], &w_ih = saved[2], &w_hh_t = saved[3],
               &gates = saved[4], &h = saved[5], &c = saved[6], &tanh_c = saved[7];
    const int64_t B = x.size(0), N = x.size(1), I = x.size(2), H = w_hh_t.size(1);
    auto dy = grad_outputs[0].contiguous();
    // Output grads per direction in the direction's own time order: [2, N, B, H].
    auto dh_out = torch::empty({2, N, B, H}, dy.options());
    dh_out[0].copy_(dy.narrow(2, 0, H).transpose(0, 1));
    dh_out[1].copy_(permute_frames(dy.narrow(2, H, H), index).transpose(0, 1));
    auto dgates = torch::empty({2, N, B, 4 * H}, dy.options());
    auto w_hh = w_hh_t.transpose(1, 2).contiguous();  // [2, 4H, H]
    for_both_directions([&](int64_t d) {
      auto dh_rec = torch::zeros({B, H}, dy.options());
      auto dc = torch::zeros({B, H}, dy.options());
      auto g = gates[d], tc = tanh_c[d], cd = c[d], dho = dh_out[d], dg = dgates[d], w = w_hh[d];
      for (int64_t t = N - 1; t >= 0; --t) {
        auto dg_t = dg[t];
        cell_backward(g[t].data_ptr<float>(), tc[t].data_ptr<float>(), cd[t].data_ptr<float>(),
                      dho[t].data_ptr<float>(), dh_rec.data_ptr<float>(), dc.data_ptr<float>(),
                      dg_t.data_ptr<float>(), B, H);
        at::mm_out(dh_rec, dg_t, w);  // dh_{t-1} from the recurrence
      }
    });
    // Weight grads over all frames at once.
    auto h_prev = h.narrow(1, 0, N).reshape({2, N * B, H});
    auto d_w_hh = torch::bmm(dgates.view({2, N * B, 4 * H}).transpose(1, 2), h_prev);  // [2,4H,H]
    auto d_bias = dgates.sum({1, 2});                                                  // [2, 4H]
    // Back to [B, N, 8H] in input frame order, for the input projection's grads.
    auto dproj = torch::empty({B, N, 8 * H}, dy.options());
    dproj.narrow(2, 0, 4 * H).copy_(dgates[0].transpose(0, 1));
    dproj.narrow(2, 4 * H, 4 * H).copy_(permute_frames(dgates[1].transpose(0, 1), index));
    auto dproj2 = dproj.view({B * N, 8 * H});
    auto d_w_ih = torch::mm(dproj2.t(), x.view({B * N, I}));  // [8H, I]
    Tensor dx;
    if (ctx->needs_input_grad(0)) dx = torch::mm(dproj2, w_ih).view({B, N, I});
    auto d_w_ih_f = d_w_ih.narrow(0, 0, 4 * H), d_w_ih_b = d_w_ih.narrow(0, 4 * H, 4 * H);
    // b_ih and b_hh get the same gradient; separate tensors, as autograd may keep them as .grad.
    return {dx,       Tensor(),  d_w_ih_f,  d_w_hh[0],        d_bias[0], d_bias[0].clone(),
            d_w_ih_b, d_w_hh[1], d_bias[1], d_bias[1].clone()};
  }
};

// torch's LSTM parameters of layer 0 of a one-layer LSTM.
struct LstmWeights {
  Tensor w_ih, w_hh, b_ih, b_hh;
};
LstmWeights lstm_weights(torch::nn::LSTMImpl& lstm) {
  auto p = lstm.named_parameters(/*recurse=*/false);
  return {p["weight_ih_l0"], p["weight_hh_l0"], p["bias_ih_l0"], p["bias_hh_l0"]};
}

}  // namespace

torch::Tensor reverse_within_lengths(const torch::Tensor& x, const torch::Tensor& lengths) {
  return permute_frames(x, reversal_index(x.size(1), lengths, x.device()));
}

BiLstmEncoderImpl::BiLstmEncoderImpl(const BiLstmEncoderOptions& options_) : options(options_) {
  if (options.input_dim() < 1 || options.hidden() < 1 || options.layers() < 1) {
    throw std::invalid_argument("BiLstmEncoder: input_dim, hidden and layers must be >= 1");
  }
  int64_t in = options.input_dim();
  if (options.input_projection() > 0) {
    projection_ = register_module(
        "projection", torch::nn::Linear(options.input_dim(), options.input_projection()));
    in = options.input_projection();
  }
  forward_lstm = register_module("forward_lstm", torch::nn::ModuleList());
  backward_lstm = register_module("backward_lstm", torch::nn::ModuleList());
  for (int64_t l = 0; l < options.layers(); ++l) {
    const auto lstm_options = torch::nn::LSTMOptions(in, options.hidden()).batch_first(true);
    forward_lstm->push_back(torch::nn::LSTM(lstm_options));
    backward_lstm->push_back(torch::nn::LSTM(lstm_options));
    in = 2 * options.hidden();
  }
}

torch::Tensor BiLstmEncoderImpl::forward(const torch::Tensor& s0, const torch::Tensor& lengths) {
  if (s0.dim() != 3 || s0.size(2) != options.input_dim()) {
    throw std::invalid_argument("BiLstmEncoder: expected S0 [B, N, " +
                                std::to_string(options.input_dim()) + "], got " +
                                c10::str(s0.sizes()));
  }
  torch::Tensor x = projection_ ? projection_->forward(s0) : s0;
  const int64_t n = s0.size(1);
  const auto index = reversal_index(n, lengths, s0.device());
  // The hand-written layer is float32 on CPU; anything else takes torch's LSTM (same numbers).
  const bool fast = x.device().is_cpu() && x.scalar_type() == torch::kFloat;
  for (int64_t l = 0; l < options.layers(); ++l) {
    // torch's semantics: dropout on the outputs of every layer but the last.
    if (l > 0 && options.dropout() > 0) x = torch::dropout(x, options.dropout(), is_training());
    auto* fw_lstm = forward_lstm[l]->as<torch::nn::LSTM>();
    auto* bw_lstm = backward_lstm[l]->as<torch::nn::LSTM>();
    if (fast) {
      const auto f = lstm_weights(*fw_lstm), b = lstm_weights(*bw_lstm);
      x = BiLstmLayerFunction::apply(x, index, f.w_ih, f.w_hh, f.b_ih, f.b_hh, b.w_ih, b.w_hh,
                                     b.b_ih, b.b_hh)[0];
    } else {
      auto fw = std::get<0>(fw_lstm->forward(x));
      auto bw = std::get<0>(bw_lstm->forward(permute_frames(x, index)));
      x = torch::cat({fw, permute_frames(bw, index)}, 2);
    }
  }
  auto valid = torch::arange(n, torch::TensorOptions().dtype(torch::kLong).device(s0.device()))
                   .unsqueeze(0) < lengths.to(torch::kLong).to(s0.device()).unsqueeze(1);
  return torch::where(valid.unsqueeze(2), x, torch::zeros_like(x));
}

void BiLstmEncoderImpl::pretty_print(std::ostream& stream) const {
  stream << "BiLstmEncoder(input=" << options.input_dim() << ", hidden=" << options.hidden()
         << "x2, layers=" << options.layers() << ", dropout=" << options.dropout()
         << ", input_projection=" << options.input_projection() << ")";
}

}  // namespace aislib::models
