#include "aislib/eval/evaluator.h"

#include <torch/torch.h>

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <memory>
#include <numeric>
#include <thread>

#include "aislib/core/error.h"
#include "aislib/core/threads.h"
#include "aislib/eval/metrics.h"
#include "aislib/models/checkpoint.h"
#include "aislib/rig/masking.h"
#include "aislib/zoo/zoo.h"

namespace aislib::eval {
namespace {

/// Sets torch's intra-op thread count for a scope.
class ThreadScope {
 public:
  explicit ThreadScope(int threads) : previous_(torch::get_num_threads()) {
    core::use_threads(threads);
  }
  ~ThreadScope() { torch::set_num_threads(previous_); }

 private:
  int previous_;
};

}  // namespace

EvalScores evaluate_sequences(const std::vector<EvalSequence>& sequences,
                              const Predictor& predictor, const rig::RigSchema& schema,
                              const EvalOptions& options) {
  const int64_t D = schema.pose_dim();
  for (const auto& s : sequences) {
    if (!s.pose.defined() || s.pose.dim() != 2 || s.pose.size(1) != D) {
      throw core::DataError("evaluation sequence '" + s.name + "' must be [N, " +
                            std::to_string(D) + "] (the rig's D)");
    }
    if (s.pose.size(0) < 2) {
      throw core::DataError("evaluation sequence '" + s.name + "' has fewer than 2 frames");
    }
  }
  ThreadScope threads(options.num_threads);
  torch::NoGradGuard no_grad;
  // Longest first, so that each batch pads little.
  std::vector<size_t> order(sequences.size());
  std::iota(order.begin(), order.end(), size_t{0});
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) {
    return sequences[a].pose.size(0) > sequences[b].pose.size(0);
  });
  EvalScores scores;
  NpssAccumulator npss_sum;
  double stl1_sum = 0, l1_sum = 0;
  scores.stl1_per_sequence.assign(sequences.size(), 0.0);
  auto by_dimension = torch::zeros({D}, torch::kDouble);
  const size_t batch = static_cast<size_t>(std::max<int64_t>(1, options.batch_size));
  for (size_t first = 0; first < order.size(); first += batch) {
    const size_t count = std::min(batch, order.size() - first);
    const int64_t N = sequences[order[first]].pose.size(0);
    auto poses = torch::zeros({static_cast<int64_t>(count), N, D}, torch::kFloat);
    auto keymask = torch::zeros({static_cast<int64_t>(count), N}, torch::kBool);
    auto lengths = torch::zeros({static_cast<int64_t>(count)}, torch::kLong);
    for (size_t i = 0; i < count; ++i) {
      const auto& s = sequences[order[first + i]];
      const int64_t n = s.pose.size(0);
      poses[i].narrow(0, 0, n).copy_(s.pose);
      lengths[i] = n;
      for (int64_t k : s.keys) {
        if (k < 0 || k >= n) {
          throw core::DataError("evaluation sequence '" + s.name + "': keypose " +
                                std::to_string(k) + " outside [0, " + std::to_string(n - 1) + "]");
        }
        keymask[i][k] = true;
      }
    }
    auto masked = rig::make_masked_batch(poses, keymask, lengths);
    auto pred = predictor(masked, schema);
    if (!pred.defined() || pred.sizes() != poses.sizes()) {
      throw core::DataError("the predictor returned " +
                            (pred.defined() ? std::string("another shape") : "nothing") +
                            " instead of p_pred [" + std::to_string(count) + ", " +
                            std::to_string(N) + ", " + std::to_string(D) + "]");
    }
    // Metrics in float64 whatever the predictor's precision.
    pred = pred.to(torch::kDouble);
    auto gt = poses.to(torch::kDouble);
    const auto parts = stl1_parts(pred, gt, masked.keymask, lengths);
    stl1_sum += parts.stl1.sum().item<double>();
    const auto per_sequence = parts.stl1.contiguous();
    for (size_t i = 0; i < count; ++i) scores.stl1_per_sequence[order[first + i]] = per_sequence[static_cast<int64_t>(i)].item<double>();
    by_dimension += parts.by_dimension.sum(0);
    l1_sum += l1(pred, gt, lengths).sum().item<double>();
    npss_sum.add(npss_parts(pred, gt, lengths));
    scores.frames += lengths.sum().item<int64_t>();
    scores.keyposes += masked.keymask.sum().item<int64_t>();
  }
  scores.sequences = static_cast<int64_t>(sequences.size());
  if (scores.sequences > 0) {
    scores.stl1 = stl1_sum / static_cast<double>(scores.sequences);
    scores.l1 = l1_sum / static_cast<double>(scores.sequences);
    scores.npss = npss_sum.value();
    by_dimension /= static_cast<double>(scores.sequences);
  }
  scores.stl1_by_dimension.assign(by_dimension.data_ptr<double>(),
                                  by_dimension.data_ptr<double>() + D);
  return scores;
}

std::vector<ControllerStl1> stl1_by_controller(const EvalScores& scores,
                                               const rig::RigSchema& schema) {
  if (static_cast<int64_t>(scores.stl1_by_dimension.size()) != schema.pose_dim()) {
    throw std::invalid_argument(
        "stl1_by_controller: the scores have " + std::to_string(scores.stl1_by_dimension.size()) +
        " dimensions but the rig has D = " + std::to_string(schema.pose_dim()));
  }
  std::vector<ControllerStl1> out;
  std::vector<int> row(schema.controllers().size(), -1);
  for (const auto& s : schema.slices()) {
    if (row[s.controller] < 0) {
      row[s.controller] = static_cast<int>(out.size());
      out.push_back({schema.controllers()[s.controller].name});
    }
    for (int d = s.offset; d < s.offset + s.width; ++d) {
      out[row[s.controller]].stl1 += scores.stl1_by_dimension[d];
    }
  }
  double total = 0;
  for (const auto& c : out) total += c.stl1;
  for (auto& c : out) c.share = total > 0 ? c.stl1 / total : 0;
  std::stable_sort(out.begin(), out.end(), [](const ControllerStl1& a, const ControllerStl1& b) {
    return a.stl1 > b.stl1;
  });
  return out;
}

EvalSubject make_subject(const std::string& spec) {
  EvalSubject subject;
  subject.label = spec;
  const std::string prefix = "baseline:";
  if (spec.rfind(prefix, 0) == 0) {
    subject.baseline = spec.substr(prefix.size());
    subject.predictor = make_baseline(subject.baseline);
    return subject;
  }
  // zoo:NAME is verified against the zoo index's sha256 before it is loaded.
  const auto path = zoo::resolve(spec);
  auto checkpoint = std::make_shared<models::Checkpoint>(models::load_checkpoint(path));
  checkpoint->model->eval();
  subject.label = zoo::zoo_name(spec) ? spec : std::filesystem::path(spec).filename().string();
  subject.schema = checkpoint->schema;
  subject.normalizer = checkpoint->normalizer;
  subject.predictor = [checkpoint, spec](const rig::MaskedBatch& batch, const rig::RigSchema&) {
    models::require_pose_dim(*checkpoint, spec, batch.s0.size(-1) - 1);
    torch::NoGradGuard no_grad;
    return checkpoint->model->forward(batch).p_pred;
  };
  return subject;
}

Lafan1Predictor lafan1_predictor(const EvalSubject& subject, const Lafan1Skeleton& skeleton) {
  if (!subject.baseline.empty()) {
    if (auto benchmark = lafan1_baseline(subject.baseline)) return *benchmark;
  }
  return lafan1_from_predictor(subject.predictor,
                               subject.schema ? *subject.schema : lafan1_schema(skeleton),
                               subject.normalizer);
}

}  // namespace aislib::eval
