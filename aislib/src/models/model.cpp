#include "aislib/models/model.h"

#include <fmt/format.h>
#include <torch/nn/modules/container/modulelist.h>

#include <sstream>
#include <stdexcept>

#include "aislib/geometry/rotations.h"
#include "aislib/rig/keypose_spline.h"

namespace aislib::models {
namespace {

void expect_shape(const torch::Tensor& t, const char* name, const std::vector<int64_t>& shape) {
  if (!t.defined() || t.sizes().vec() != shape) {
    throw std::invalid_argument(std::string("model input ") + name + ": expected shape " +
                                c10::str(c10::IntArrayRef(shape)) + ", got " +
                                (t.defined() ? c10::str(t.sizes()) : std::string("undefined")));
  }
}

torch::Tensor zero_padding(const torch::Tensor& t, const torch::Tensor& valid3) {
  if (!t.defined()) return t;
  return torch::where(valid3, t, torch::zeros_like(t));
}

/// The mean keypose of every window on `slots`, zero elsewhere: [B, 1, D].
torch::Tensor keypose_centre(const rig::MaskedBatch& batch, const torch::Tensor& slots, int64_t d) {
  const auto key = batch.keymask.unsqueeze(2).to(batch.p_prev.scalar_type());
  auto keyposes = batch.p_prev.index_select(2, slots) * key;  // at a keypose p_prev is the keypose
  auto mean = keyposes.sum(1, true) / key.sum(1, true).clamp_min(1.0);
  return torch::zeros({batch.p_prev.size(0), 1, d}, batch.p_prev.options()).index_copy(2, slots, mean);
}

}  // namespace

torch::Tensor with_time_features(const torch::Tensor& s0, const rig::MaskedBatch& batch) {
  // Padding: prev = next = the last real frame, w = 0, so both features are 0 there.
  auto gap = (batch.next_index - batch.prev_index).to(s0.scalar_type());
  auto features = torch::stack({batch.w.to(s0.scalar_type()), torch::log1p(gap) / 4.0}, -1);
  return torch::cat({s0, features}, -1);
}

ModelImpl::ModelImpl(std::shared_ptr<Encoder> encoder_, std::shared_ptr<Head> head_,
                     const ModelOptions& options_)
    : encoder(std::move(encoder_)), head(std::move(head_)), options(options_) {
  if (!encoder || !head) throw std::invalid_argument("Model needs an encoder and a head");
  encoder = register_module("encoder", encoder);
  head = register_module("head", head);
}

ModelOutput ModelImpl::forward(const rig::MaskedBatch& batch) { return run(batch, nullptr); }

ModelOutput ModelImpl::forward_train(const rig::MaskedBatch& batch, const torch::Tensor& target) {
  return run(batch, &target);
}

ModelOutput ModelImpl::run(const rig::MaskedBatch& batch, const torch::Tensor* target) {
  if (!batch.s0.defined() || batch.s0.dim() != 3) {
    throw std::invalid_argument("model input s0: expected [B, N, D+1]");
  }
  const int64_t b = batch.s0.size(0), n = batch.s0.size(1), d = batch.s0.size(2) - 1;
  expect_shape(batch.p_prev, "p_prev", {b, n, d});
  expect_shape(batch.p_next, "p_next", {b, n, d});
  expect_shape(batch.w, "w", {b, n});
  expect_shape(batch.keymask, "keymask", {b, n});
  expect_shape(batch.valid, "valid", {b, n});
  expect_shape(batch.lengths, "lengths", {b});

  if (target) expect_shape(*target, "target", {b, n, d});
  torch::Tensor interpolated;
  if (!options.interpolated().empty()) {
    const auto problem = rig::slot_list_problem(options.interpolated(), d);
    if (!problem.empty()) throw std::invalid_argument("interpolated " + problem);
    interpolated = torch::tensor(options.interpolated(), torch::kLong).to(batch.s0.device());
  }
  // Re-centring: the encoder and the head see a shifted batch; p_pred is shifted back below.
  torch::Tensor centre, shifted_target;
  rig::MaskedBatch seen = batch;
  if (!options.recentred().empty()) {
    const auto problem = rig::slot_list_problem(options.recentred(), d);
    if (!problem.empty()) throw std::invalid_argument("recentred " + problem);
    centre = keypose_centre(batch, torch::tensor(options.recentred(), torch::kLong).to(batch.s0.device()), d);
    const auto key = batch.keymask.unsqueeze(2).to(centre.scalar_type());
    seen.s0 = torch::cat({batch.s0.narrow(2, 0, d) - centre * key, batch.s0.narrow(2, d, 1)}, 2);
    seen.p_prev = batch.p_prev - centre;
    seen.p_next = batch.p_next - centre;
    if (target) shifted_target = *target - centre;
  }
  auto s0 = interpolated.defined() ? seen.s0.index_fill(2, interpolated, 0.0) : seen.s0;
  if (options.time_features()) s0 = with_time_features(s0, seen);
  auto h = encoder->forward(s0, seen.lengths);
  ModelOutput out = target ? head->forward_train(h, seen, centre.defined() ? shifted_target : *target)
                           : head->forward(h, seen);
  if (centre.defined()) {
    out.p_pred = out.p_pred + centre;
    if (out.p_interp.defined()) out.p_interp = out.p_interp + centre;
    if (out.p_synth.defined()) out.p_synth = out.p_synth + centre;
  }
  if (out.p_pred.size(-1) != d) {
    throw std::invalid_argument(
        fmt::format("the head predicts D = {} but the batch has D = {}", out.p_pred.size(-1), d));
  }
  if (interpolated.defined()) {
    torch::Tensor fixed;
    if (options.interpolated_spline()) {
      // The spline of those slots alone: every slot is splined on its own.
      torch::NoGradGuard no_grad;
      rig::MaskedBatch slots = batch;
      slots.p_prev = batch.p_prev.index_select(2, interpolated);
      slots.p_next = batch.p_next.index_select(2, interpolated);
      fixed = rig::keypose_spline(slots, {*options.interpolated_spline()});
    } else {
      const auto w = batch.w.to(batch.p_prev.scalar_type()).unsqueeze(2);
      fixed = lerp_keyposes(batch.p_prev.index_select(2, interpolated),
                            batch.p_next.index_select(2, interpolated), w);
    }
    out.p_pred = out.p_pred.index_copy(2, interpolated, fixed.to(out.p_pred.scalar_type()));
  }
  if (options.enforce_keyposes()) {
    // At a keypose l(t) = t, so p_prev holds the input keypose itself.
    out.p_pred = torch::where(batch.keymask.unsqueeze(2), batch.p_prev, out.p_pred);
  }
  // Training windows have no padding: five [B, N, D] selects (and their backward) would copy.
  if (batch.valid.all().item<bool>()) return out;
  const auto valid3 = batch.valid.unsqueeze(2);
  out.p_pred = zero_padding(out.p_pred, valid3);
  out.alpha = zero_padding(out.alpha, valid3);
  out.beta = zero_padding(out.beta, valid3);
  out.p_interp = zero_padding(out.p_interp, valid3);
  out.p_synth = zero_padding(out.p_synth, valid3);
  return out;
}

void ModelImpl::pretty_print(std::ostream& stream) const {
  stream << "Model(encoder=" << encoder->name() << ", head=" << head->name()
         << ", enforce_keyposes=" << (options.enforce_keyposes() ? "true" : "false");
  if (options.time_features()) stream << ", time_features=true";
  if (!options.interpolated().empty()) {
    stream << ", interpolated=" << options.interpolated().size() << " slots";
  }
  if (!options.recentred().empty()) stream << ", recentred=" << options.recentred().size() << " slots";
  stream << ")";
}

int64_t count_parameters(const torch::nn::Module& module) {
  int64_t total = 0;
  for (const auto& p : module.parameters(/*recurse=*/true)) total += p.numel();
  return total;
}

namespace {

std::string group_digits(int64_t n) {
  std::string digits = std::to_string(n), out;
  for (size_t i = 0; i < digits.size(); ++i) {
    if (i > 0 && (digits.size() - i) % 3 == 0) out += ',';
    out += digits[i];
  }
  return out;
}

// One row per submodule that holds parameters; a list's items appear as "<list>.<i>" directly
// under the list's owner.
void add_rows(const torch::nn::Module& module, const std::string& name, int depth,
              std::vector<std::pair<std::string, int64_t>>& rows) {
  const int64_t count = count_parameters(module);
  if (count == 0) return;
  if (dynamic_cast<const torch::nn::ModuleListImpl*>(&module) != nullptr) {
    for (const auto& item : module.named_children()) {
      add_rows(*item.value(), name + "." + item.key(), depth, rows);
    }
    return;
  }
  rows.emplace_back(std::string(2 * static_cast<size_t>(depth), ' ') + name, count);
  for (const auto& child : module.named_children()) {
    add_rows(*child.value(), child.key(), depth + 1, rows);
  }
}

}  // namespace

std::string summarize(const ModelImpl& model) {
  std::ostringstream os;
  os << model << "\n";  // torch prints the module tree through each module's pretty_print
  std::vector<std::pair<std::string, int64_t>> rows;
  for (const auto& child : model.named_children()) add_rows(*child.value(), child.key(), 0, rows);
  size_t width = 9;
  for (const auto& r : rows) width = std::max(width, r.first.size());
  os << "\n" << fmt::format("{:<{}}  {:>12}\n", "submodule", width, "parameters");
  for (const auto& [name, count] : rows) {
    os << fmt::format("{:<{}}  {:>12}\n", name, width, group_digits(count));
  }
  os << fmt::format("{:<{}}  {:>12}\n", "total", width, group_digits(count_parameters(model)));
  return os.str();
}

torch::Tensor to_valid_rotations(const torch::Tensor& p, const PoseLayout& layout) {
  if (layout.rotation_offsets.empty()) return p;
  auto out = p.clone();
  for (int64_t offset : layout.rotation_offsets) {
    auto block = p.narrow(-1, offset, 6);
    out.narrow(-1, offset, 6).copy_(geometry::matrix_to_sixd(geometry::sixd_to_matrix(block)));
  }
  return out;
}

}  // namespace aislib::models
