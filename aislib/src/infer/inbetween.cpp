#include "aislib/infer/inbetween.h"

#include <torch/torch.h>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "aislib/core/error.h"
#include "aislib/core/files.h"
#include "aislib/models/model.h"
#include "aislib/rig/masking.h"
#include "aislib/zoo/zoo.h"

namespace aislib::infer {

void validate_keys(const std::vector<int64_t>& keys, int64_t num_frames) {
  if (keys.size() < 2)
    throw core::DataError("need at least 2 keyposes, got " + std::to_string(keys.size()));
  for (size_t i = 0; i < keys.size(); ++i) {
    if (keys[i] < 0 || keys[i] >= num_frames) {
      throw core::DataError("keypose " + std::to_string(keys[i]) + " is out of range [0, " +
                            std::to_string(num_frames - 1) + "]");
    }
    if (i > 0 && keys[i] <= keys[i - 1]) {
      throw core::DataError("keyposes must be sorted and unique: " + std::to_string(keys[i]) +
                            " after " + std::to_string(keys[i - 1]));
    }
  }
}

namespace {

std::vector<int64_t> parse_numbers(const std::string& text, const std::string& where) {
  std::vector<int64_t> out;
  std::string token;
  auto flush = [&] {
    if (token.empty()) return;
    size_t used = 0;
    int64_t v = 0;
    try {
      v = std::stoll(token, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used != token.size())
      throw core::Error(core::ErrorClass::kUsage,
                        where + ": '" + token + "' is not a frame number");
    out.push_back(v);
    token.clear();
  };
  for (char c : text) {
    if (c == ',' || std::isspace(static_cast<unsigned char>(c))) {
      flush();
    } else {
      token += c;
    }
  }
  flush();
  return out;
}

}  // namespace

std::vector<int64_t> parse_key_list(const std::string& text) {
  return parse_numbers(text, "--keys");
}

std::vector<int64_t> read_key_file(const std::string& path) {
  std::istringstream in(core::read_text_file(path));
  std::string line, body;
  while (std::getline(in, line)) body += line.substr(0, line.find('#')) + "\n";
  return parse_numbers(body, path);
}

std::string rig_counts(const rig::RigSchema& input, const rig::RigSchema& model) {
  const auto& a = input.controllers();
  const auto& b = model.controllers();
  std::string first;
  // A controller one rig lacks says most; then one the other lacks; then order or attributes.
  for (size_t i = 0; i < a.size() && first.empty(); ++i) {
    if (model.find_controller(a[i].name) < 0)
      first = "'" + a[i].name + "', the input's controller " + std::to_string(i) +
              ", which the checkpoint's rig lacks";
  }
  for (size_t i = 0; i < b.size() && first.empty(); ++i) {
    if (input.find_controller(b[i].name) < 0)
      first = "'" + b[i].name + "', the checkpoint's controller " + std::to_string(i) +
              ", which the input lacks";
  }
  for (size_t i = 0; i < std::min(a.size(), b.size()) && first.empty(); ++i) {
    if (a[i].name != b[i].name) {
      first = "'" + a[i].name + "' at position " + std::to_string(i) +
              ", where the checkpoint has '" + b[i].name + "'";
    } else if (!rig::RigSchema({a[i]}).difference(rig::RigSchema({b[i]})).empty()) {
      first = "'" + a[i].name + "', whose attributes differ";
    }
  }
  return "the input has " + std::to_string(a.size()) + " controllers, the checkpoint " +
         std::to_string(b.size()) + (first.empty() ? "" : "; the first that differs: " + first);
}

void check_rig(const rig::RigSchema& clip_schema, const rig::RigSchema& model_schema) {
  const auto diff = clip_schema.difference(model_schema);
  if (!diff.empty()) {
    throw core::DataError("the rig does not match the checkpoint's schema: " + diff + " (" +
                          rig_counts(clip_schema, model_schema) + ")");
  }
}

std::vector<std::pair<int64_t, int64_t>> retake_segments(const std::vector<int64_t>& new_keys,
                                                         const std::vector<int64_t>& fixed_frames,
                                                         int64_t num_frames) {
  std::vector<std::pair<int64_t, int64_t>> ranges;
  for (int64_t f : fixed_frames) {
    auto it = std::lower_bound(new_keys.begin(), new_keys.end(), f);
    if (it == new_keys.end() || *it != f)
      throw core::DataError("fixed frame " + std::to_string(f) + " is not a keypose");
    const int64_t l = it == new_keys.begin() ? -1 : *(it - 1);
    const int64_t r = it + 1 == new_keys.end() ? num_frames : *(it + 1);
    ranges.emplace_back(l + 1, r);  // frames l+1 .. r-1
  }
  std::sort(ranges.begin(), ranges.end());
  std::vector<std::pair<int64_t, int64_t>> merged;
  for (const auto& r : ranges) {
    if (!merged.empty() && r.first <= merged.back().second) {
      merged.back().second = std::max(merged.back().second, r.second);
    } else {
      merged.push_back(r);
    }
  }
  return merged;
}

int64_t run_training_window(const std::string& checkpoint_path) {
  const auto run = zoo::run_folder(checkpoint_path);
  if (!run) return 0;
  try {
    const auto j = nlohmann::json::parse(core::read_text_file(*run + "/config.json"));
    if (j.contains("data") && j["data"].contains("window"))
      return j["data"]["window"].get<int64_t>();
  } catch (const std::exception&) {
    // not a run's config
  }
  return 0;
}

Inbetweener::Inbetweener(const std::string& checkpoint_path)
    : Inbetweener(models::load_checkpoint(zoo::resolve(checkpoint_path))) {}

Inbetweener::Inbetweener(models::Checkpoint checkpoint) : checkpoint_(std::move(checkpoint)) {
  checkpoint_.model->eval();
}

std::string Inbetweener::head_name() const { return checkpoint_.model->head->name(); }

std::vector<std::pair<int64_t, int64_t>> inference_windows(const std::vector<int64_t>& keys,
                                                           int64_t window) {
  std::vector<std::pair<int64_t, int64_t>> out;
  if (keys.size() < 2) return out;
  if (window <= 0) return {{keys.front(), keys.back()}};
  size_t i = 0;
  while (i + 1 < keys.size()) {
    size_t j = i + 1;  // at least one gap per window
    while (j + 1 < keys.size() && keys[j + 1] - keys[i] + 1 <= window) ++j;
    out.emplace_back(keys[i], keys[j]);
    i = j;
  }
  return out;
}

InferResult Inbetweener::infer(const rig::Clip& clip, const std::vector<int64_t>& keys) const {
  check_rig(clip.schema, schema());
  const int64_t N = clip.num_frames();
  validate_keys(keys, N);
  const auto& sch = schema();
  const int64_t D = sch.pose_dim();
  const auto input = clip.pose.to(torch::kFloat);
  const auto windows = inference_windows(keys, window_);
  const int64_t B = static_cast<int64_t>(windows.size());
  int64_t Lmax = 0;
  for (const auto& [s, e] : windows) Lmax = std::max(Lmax, e - s + 1);
  auto poses = torch::zeros({B, Lmax, D});
  auto keymask = torch::zeros({B, Lmax}, torch::kBool);
  auto lengths = torch::zeros({B}, torch::kLong);
  std::vector<torch::Tensor> offsets;
  const auto& norm = checkpoint_.normalizer;
  for (int64_t b = 0; b < B; ++b) {
    const auto [s, e] = windows[b];
    const int64_t L = e - s + 1;
    std::vector<int64_t> local;
    for (int64_t k : keys) {
      if (k >= s && k <= e) local.push_back(k - s);
    }
    auto mask = rig::keymask_from_indices(local, L);
    // Only keyposes are read: the in-betweens of the input are zeroed so that nothing leaks in.
    auto span = input.narrow(0, s, L) * mask.unsqueeze(1).to(torch::kFloat);
    auto relative = rig::make_root_relative(span, sch, clip.root_controller);
    offsets.push_back(span.narrow(0, 0, 1) - relative.narrow(0, 0, 1));  // [1, D], 0 off the root
    poses[b].narrow(0, 0, L).copy_(norm ? norm->normalise(relative) : relative);
    keymask[b].narrow(0, 0, L).copy_(mask);
    lengths[b] = L;
  }
  auto batch = rig::make_masked_batch(poses, keymask, lengths);
  const auto t0 = std::chrono::steady_clock::now();
  models::ModelOutput out;
  {
    torch::NoGradGuard no_grad;
    out = checkpoint_.model.ptr()->forward(batch);
  }
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  const auto layout = models::PoseLayout::from_schema(sch);
  auto pose = input.clone();
  auto alpha = out.alpha.defined() ? torch::zeros({N, D}) : torch::Tensor();
  auto beta = out.beta.defined() ? torch::zeros({N, D}) : torch::Tensor();
  for (int64_t b = 0; b < B; ++b) {
    const auto [s, e] = windows[b];
    const int64_t L = e - s + 1;
    auto p = models::to_valid_rotations(out.p_pred[b].narrow(0, 0, L), layout);
    if (norm) p = norm->denormalise(p);
    pose.narrow(0, s, L).copy_(p + offsets[b]);
    if (alpha.defined()) alpha.narrow(0, s, L).copy_(out.alpha[b].narrow(0, 0, L));
    if (beta.defined()) beta.narrow(0, s, L).copy_(out.beta[b].narrow(0, 0, L));
  }
  const int64_t a = keys.front(), z = keys.back();
  if (a > 0) pose.narrow(0, 0, a).copy_(input[a].expand({a, D}));
  if (z < N - 1) pose.narrow(0, z + 1, N - 1 - z).copy_(input[z].expand({N - 1 - z, D}));
  auto key_index = torch::tensor(keys, torch::kLong);
  pose.index_copy_(0, key_index, input.index_select(0, key_index));  // keyposes exactly

  InferResult result;
  result.clip = clip;
  result.clip.pose = pose;
  if (clip.discrete.defined() && clip.discrete.size(1) > 0) {
    result.clip.discrete = rig::hold_discrete(clip.discrete, keys);
  } else if (clip.discrete.defined()) {
    result.clip.discrete = clip.discrete.clone();
  }
  result.alpha = alpha;
  result.beta = beta;
  result.keys = keys;
  result.seconds = seconds;
  return result;
}

InferResult Inbetweener::retake(const rig::Clip& clip, const InferResult& previous,
                                const std::vector<Fix>& fixes, bool locality) const {
  const int64_t N = clip.num_frames();
  const int64_t D = schema().pose_dim();
  if (previous.clip.num_frames() != N) {
    throw core::DataError("retake: the previous result has " +
                          std::to_string(previous.clip.num_frames()) + " frames, the clip " +
                          std::to_string(N));
  }
  rig::Clip edited = clip;
  edited.pose = clip.pose.to(torch::kFloat).clone();
  if (clip.discrete.defined()) edited.discrete = clip.discrete.clone();
  std::set<int64_t> keys(previous.keys.begin(), previous.keys.end());
  std::vector<int64_t> fixed;
  for (const auto& fix : fixes) {
    if (fix.frame < 0 || fix.frame >= N) {
      throw core::DataError("fixed frame " + std::to_string(fix.frame) + " is out of range [0, " +
                            std::to_string(N - 1) + "]");
    }
    if (!fix.pose.defined() || fix.pose.dim() != 1 || fix.pose.size(0) != D) {
      throw core::DataError("fixed frame " + std::to_string(fix.frame) +
                            ": the pose must have D = " + std::to_string(D) + " values");
    }
    edited.pose[fix.frame].copy_(fix.pose.to(torch::kFloat));
    if (fix.discrete.defined() && edited.discrete.defined())
      edited.discrete[fix.frame].copy_(fix.discrete);
    keys.insert(fix.frame);
    fixed.push_back(fix.frame);
  }
  std::vector<int64_t> new_keys(keys.begin(), keys.end());
  auto full = infer(edited, new_keys);
  if (!locality) return full;

  InferResult out = previous;
  out.clip.pose = previous.clip.pose.clone();
  if (previous.clip.discrete.defined()) out.clip.discrete = previous.clip.discrete.clone();
  if (previous.alpha.defined()) out.alpha = previous.alpha.clone();
  if (previous.beta.defined()) out.beta = previous.beta.clone();
  for (const auto& [first, last] : retake_segments(new_keys, fixed, N)) {
    const int64_t len = last - first;
    if (len <= 0) continue;
    out.clip.pose.narrow(0, first, len).copy_(full.clip.pose.narrow(0, first, len));
    if (out.clip.discrete.defined() && out.clip.discrete.size(1) > 0) {
      out.clip.discrete.narrow(0, first, len).copy_(full.clip.discrete.narrow(0, first, len));
    }
    if (out.alpha.defined() && full.alpha.defined())
      out.alpha.narrow(0, first, len).copy_(full.alpha.narrow(0, first, len));
    if (out.beta.defined() && full.beta.defined())
      out.beta.narrow(0, first, len).copy_(full.beta.narrow(0, first, len));
  }
  out.keys = new_keys;
  out.seconds = previous.seconds + full.seconds;
  return out;
}

std::vector<int64_t> synthesis_frames(const InferResult& result, double threshold) {
  if (!result.beta.defined()) {
    throw core::DataError(
        "the model has no blending gate beta (keys-only output needs the AIS head)");
  }
  auto mean = result.beta.mean(1).contiguous();
  std::set<int64_t> frames(result.keys.begin(), result.keys.end());
  const float* m = mean.data_ptr<float>();
  for (int64_t t = result.keys.front(); t <= result.keys.back(); ++t) {
    if (m[t] > threshold) frames.insert(t);
  }
  return {frames.begin(), frames.end()};
}

}  // namespace aislib::infer
