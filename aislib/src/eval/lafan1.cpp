#include "aislib/eval/lafan1.h"

#include <torch/torch.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <future>
#include <stdexcept>
#include <thread>

#include "aislib/core/error.h"
#include "aislib/core/logging.h"
#include "aislib/eval/metrics.h"
#include "aislib/geometry/kinematics.h"
#include "aislib/geometry/rotations.h"
#include "aislib/io/bvh.h"
#include "aislib/rig/masking.h"

namespace aislib::eval {
namespace fs = std::filesystem;
namespace {

constexpr double kPi = 3.14159265358979323846;

/// One clip as the benchmark reads it: local quaternions [F, J, 4] and root positions [F, 3].
struct Lafan1Clip {
  std::string name;
  Lafan1Skeleton skeleton;
  torch::Tensor quats;
  torch::Tensor root;
};

int axis_of(io::BvhChannel c) {
  switch (c) {
    case io::BvhChannel::kXposition:
    case io::BvhChannel::kXrotation:
      return 0;
    case io::BvhChannel::kYposition:
    case io::BvhChannel::kYrotation:
      return 1;
    default:
      return 2;
  }
}

bool is_position(io::BvhChannel c) {
  return c == io::BvhChannel::kXposition || c == io::BvhChannel::kYposition ||
         c == io::BvhChannel::kZposition;
}

/// The benchmark's sign continuity: q[t] is negated when its dot product with the (already fixed)
/// q[t-1] is negative. Equivalent to a cumulative product of the pairwise signs. x [F, ..., 4].
torch::Tensor sign_continuous(const torch::Tensor& q) {
  if (q.size(0) < 2) return q;
  auto dots = (q.narrow(0, 1, q.size(0) - 1) * q.narrow(0, 0, q.size(0) - 1)).sum(-1, true);
  auto flips = torch::where(dots < 0, -torch::ones_like(dots), torch::ones_like(dots));
  auto signs = torch::cat({torch::ones_like(flips.narrow(0, 0, 1)), flips.cumprod(0)}, 0);
  return q * signs;
}

/// Unit quaternion of a rotation by `angle` [F] about a coordinate axis: [F, 4].
torch::Tensor axis_quat(const torch::Tensor& angle, int axis) {
  auto q = torch::zeros({angle.size(0), 4}, angle.options());
  q.select(1, 0).copy_(torch::cos(angle / 2));
  q.select(1, 1 + axis).copy_(torch::sin(angle / 2));
  return q;
}

Lafan1Clip read_lafan1_clip(const std::string& path) {
  const auto bvh = io::read_bvh(path);
  const int64_t F = bvh.num_frames, J = static_cast<int64_t>(bvh.joints.size());
  const int C = bvh.num_channels();
  if (F <= 0 || J == 0) throw core::DataError(path + ": no frames or no joints");
  auto motion =
      torch::from_blob(const_cast<double*>(bvh.motion.data()), {F, C}, torch::kDouble).clone();
  Lafan1Clip clip;
  clip.name = fs::path(path).stem().string();
  std::vector<double> offsets;
  std::vector<torch::Tensor> quats;
  for (int64_t j = 0; j < J; ++j) {
    const auto& joint = bvh.joints[j];
    clip.skeleton.joint_names.push_back(joint.name);
    clip.skeleton.parents.push_back(joint.parent);
    offsets.insert(offsets.end(), joint.offset.begin(), joint.offset.end());
    const int base = bvh.channel_offset(static_cast<int>(j));
    // Intrinsic Euler angles in channel order: q = q_first ⊗ (q_second ⊗ q_third).
    auto q = torch::zeros({F, 4}, torch::kDouble);
    q.select(1, 0).fill_(1);
    std::vector<torch::Tensor> factors;
    for (size_t c = 0; c < joint.channels.size(); ++c) {
      const auto ch = joint.channels[c];
      if (j == 0 && is_position(ch)) continue;
      if (is_position(ch)) {
        throw core::DataError(path + ": joint '" + joint.name +
                              "' has position channels; LaFAN1 moves the root only");
      }
      factors.push_back(
          axis_quat(motion.select(1, base + static_cast<int64_t>(c)) * (kPi / 180), axis_of(ch)));
    }
    for (auto it = factors.rbegin(); it != factors.rend(); ++it)
      q = geometry::quat_multiply(*it, q);
    quats.push_back(q);
  }
  clip.skeleton.offsets = torch::tensor(offsets, torch::kDouble).view({J, 3});
  clip.quats = sign_continuous(torch::stack(quats, 1));  // fixed at load, over the whole clip
  // The root's position channels replace its OFFSET.
  clip.root = clip.skeleton.offsets[0].unsqueeze(0).repeat({F, 1});
  const int root_base = bvh.channel_offset(0);
  for (size_t c = 0; c < bvh.joints[0].channels.size(); ++c) {
    const auto ch = bvh.joints[0].channels[c];
    if (is_position(ch)) {
      clip.root.select(1, axis_of(ch)).copy_(motion.select(1, root_base + static_cast<int64_t>(c)));
    }
  }
  return clip;
}

std::vector<Lafan1Clip> read_clips(const std::vector<std::string>& files) {
  // BVH parsing is plain C++: read a few files at a time.
  const size_t workers = std::max(1u, std::min(4u, std::thread::hardware_concurrency()));
  std::vector<Lafan1Clip> clips(files.size());
  for (size_t first = 0; first < files.size(); first += workers) {
    std::vector<std::future<Lafan1Clip>> jobs;
    for (size_t i = first; i < std::min(files.size(), first + workers); ++i) {
      jobs.push_back(std::async(std::launch::async, read_lafan1_clip, files[i]));
    }
    for (size_t i = 0; i < jobs.size(); ++i) clips[first + i] = jobs[i].get();
  }
  for (const auto& c : clips) {
    if (c.skeleton.joint_names != clips.front().skeleton.joint_names ||
        c.skeleton.parents != clips.front().skeleton.parents) {
      throw core::DataError("LaFAN1 clip '" + c.name + "' has a different hierarchy from '" +
                            clips.front().name + "'");
    }
  }
  return clips;
}

/// Windows of one clip, preprocessed: [W, T, J, 4] and [W, T, 3].
std::pair<torch::Tensor, torch::Tensor> clip_windows(const Lafan1Clip& clip, int64_t window,
                                                     int64_t stride, int64_t past,
                                                     std::vector<int64_t>* starts) {
  const int64_t F = clip.quats.size(0);
  std::vector<int64_t> first;
  for (int64_t i = 0; i + window < F; i += stride) first.push_back(i);  // the benchmark's `<`
  if (starts) *starts = first;
  const int64_t J = clip.quats.size(1);
  if (first.empty()) {
    return {torch::zeros({0, window, J, 4}, torch::kDouble),
            torch::zeros({0, window, 3}, torch::kDouble)};
  }
  auto idx = torch::tensor(first, torch::kLong).unsqueeze(1) + torch::arange(window).unsqueeze(0);
  auto q = clip.quats.index_select(0, idx.flatten()).view({-1, window, J, 4});
  auto x = clip.root.index_select(0, idx.flatten()).view({-1, window, 3});
  // Centre: subtract the window's mean root XZ.
  auto xz = x.index({torch::indexing::Slice(), torch::indexing::Slice(),
                     torch::tensor(std::vector<int64_t>{0, 2})})
                .mean(1, true);
  x.select(2, 0).sub_(xz.select(2, 0));
  x.select(2, 2).sub_(xz.select(2, 1));
  // Face +X at frame past-1: forward = root's local +Y rotated by its global rotation, on XZ.
  auto key = q.select(1, past - 1).select(1, 0);  // [W, 4]; the root's global = local rotation
  auto up = torch::zeros({key.size(0), 3}, torch::kDouble);
  up.select(1, 1).fill_(1);
  auto forward = geometry::quat_rotate(key, up);
  forward.select(1, 1).zero_();
  forward = forward / forward.norm(2, -1, true);
  // The rotation from +X to forward, quat_between((1,0,0), f) = normalise([1 + f·x, x × f]).
  auto yrot = torch::stack({1 + forward.select(1, 0), torch::zeros_like(forward.select(1, 0)),
                            -forward.select(1, 2), torch::zeros_like(forward.select(1, 0))},
                           1);
  yrot = yrot / yrot.norm(2, -1, true);
  auto inv = geometry::quat_conjugate(yrot);
  auto root_q = geometry::quat_multiply(inv.unsqueeze(1), q.select(2, 0));  // [W, T, 4]
  q.select(2, 0).copy_(root_q);
  x = geometry::quat_rotate(inv.unsqueeze(1).expand({-1, window, 4}), x);
  return {q, x};
}

Lafan1Windows windows_of(const std::vector<Lafan1Clip>& clips, int64_t window, int64_t stride,
                         int64_t past) {
  if (window <= past) throw std::invalid_argument("LaFAN1 window must be longer than past frames");
  Lafan1Windows out;
  std::vector<torch::Tensor> qs, xs;
  for (const auto& clip : clips) {
    std::vector<int64_t> starts;
    auto [q, x] = clip_windows(clip, window, stride, past, &starts);
    qs.push_back(q);
    xs.push_back(x);
    for (int64_t s : starts) {
      out.clips.push_back(clip.name);
      out.starts.push_back(s);
    }
  }
  out.local_quats = torch::cat(qs, 0);
  out.root_positions = torch::cat(xs, 0);
  return out;
}

torch::Tensor fk_positions(const torch::Tensor& q, const torch::Tensor& root,
                           const Lafan1Skeleton& sk) {
  return geometry::forward_kinematics(q, sk.offsets, root, sk.parents).global_positions;
}

/// The benchmark's quat_normalize: q / (|q| + 1e-8).
torch::Tensor benchmark_normalize(const torch::Tensor& q) {
  return q / (q.norm(2, -1, /*keepdim=*/true) + 1e-8);
}

/// The benchmark's Interp rotation (utils.interpolate_local): both keys normalised, shortest-path
/// SLERP as its quat_slerp (plain lerp where 1 - |q0·q1| < 0.01), the result normalised again.
/// q0, q1 [..., 4], a [...].
torch::Tensor benchmark_slerp(const torch::Tensor& q0_in, const torch::Tensor& q1_in,
                              const torch::Tensor& a) {
  const auto q0 = benchmark_normalize(q0_in);
  auto q1 = benchmark_normalize(q1_in);
  auto dot = (q0 * q1).sum(-1);
  q1 = torch::where((dot < 0).unsqueeze(-1), -q1, q1);
  dot = dot.abs();
  auto linear = (1 - dot) < 0.01;
  auto omega = torch::acos(torch::where(linear, torch::zeros_like(dot), dot));
  auto sin_omega = torch::where(linear, torch::ones_like(omega), torch::sin(omega));
  auto w0 = torch::where(linear, 1 - a, torch::sin((1 - a) * omega) / sin_omega);
  auto w1 = torch::where(linear, a, torch::sin(a * omega) / sin_omega);
  return benchmark_normalize(w0.unsqueeze(-1) * q0 + w1.unsqueeze(-1) * q1);
}

}  // namespace

std::vector<std::string> lafan1_files(const std::string& folder,
                                      const std::vector<std::string>& subjects) {
  if (!fs::is_directory(folder)) throw core::IoError("LaFAN1 folder '" + folder + "' not found");
  std::vector<std::string> files;
  for (const auto& entry : fs::directory_iterator(folder)) {
    if (entry.path().extension() != ".bvh") continue;
    const std::string stem = entry.path().stem().string();
    const auto cut = stem.rfind('_');
    if (cut == std::string::npos) continue;
    const std::string subject = stem.substr(cut + 1);
    if (std::find(subjects.begin(), subjects.end(), subject) != subjects.end()) {
      files.push_back(entry.path().string());
    }
  }
  std::sort(files.begin(), files.end());
  if (files.empty()) {
    std::string list;
    for (const auto& s : subjects) list += (list.empty() ? "" : ", ") + s;
    throw core::IoError("no LaFAN1 clips of " + list + " in '" + folder + "'");
  }
  return files;
}

Lafan1Windows lafan1_windows(const std::vector<std::string>& files, int64_t window, int64_t stride,
                             int64_t past, Lafan1Skeleton* skeleton) {
  if (files.empty()) throw std::invalid_argument("lafan1_windows: no files");
  auto clips = read_clips(files);
  if (skeleton) *skeleton = clips.front().skeleton;
  return windows_of(clips, window, stride, past);
}

Lafan1Benchmark load_lafan1(const std::vector<std::string>& train_files,
                            const std::vector<std::string>& test_files,
                            const Lafan1Options& options) {
  if (train_files.empty() || test_files.empty()) {
    throw std::invalid_argument("load_lafan1: needs training and test files");
  }
  for (int64_t gap : options.gaps) {
    if (gap < 1 || options.past + gap + options.future > options.test_window) {
      throw std::invalid_argument("LaFAN1 gap " + std::to_string(gap) +
                                  " does not fit the test window of " +
                                  std::to_string(options.test_window) + " frames");
    }
  }
  Lafan1Benchmark bench;
  bench.options = options;
  // Statistics clip by clip (Chan et al.'s pairwise merge of mean and M2) to bound memory.
  auto train = read_clips(train_files);
  bench.skeleton = train.front().skeleton;
  const int64_t J = static_cast<int64_t>(bench.skeleton.parents.size());
  double count = 0;
  auto mean = torch::zeros({J * 3}, torch::kDouble);
  auto m2 = torch::zeros({J * 3}, torch::kDouble);
  for (const auto& clip : train) {
    auto [q, x] =
        clip_windows(clip, options.stats_window, options.stats_stride, options.past, nullptr);
    if (q.size(0) == 0) continue;
    bench.train_windows += q.size(0);
    auto pos = fk_positions(q, x, bench.skeleton).reshape({-1, J * 3});
    const double n = static_cast<double>(pos.size(0));
    auto m = pos.mean(0);
    auto d = m - mean;
    const double total = count + n;
    mean = mean + d * (n / total);
    m2 = m2 + (pos - m).square().sum(0) + d.square() * (count * n / total);
    count = total;
  }
  if (count == 0) throw core::DataError("no LaFAN1 training window fits the clips given");
  bench.position_mean = mean;
  bench.position_std = (m2 / count).sqrt();
  train.clear();
  auto test = read_clips(test_files);
  if (test.front().skeleton.joint_names != bench.skeleton.joint_names) {
    throw core::DataError("LaFAN1 test clips have a different hierarchy from the training clips");
  }
  bench.test = windows_of(test, options.test_window, options.test_stride, options.past);
  if (bench.test.size() == 0) throw core::DataError("no LaFAN1 test window fits the clips given");
  core::log_info("LaFAN1: {} training windows from {} clips, {} test windows from {} clips",
                 bench.train_windows, train_files.size(), bench.test.size(), test_files.size());
  return bench;
}

Lafan1Benchmark load_lafan1(const std::string& folder, const Lafan1Options& options) {
  return load_lafan1(lafan1_files(folder, options.train_subjects),
                     lafan1_files(folder, {options.test_subject}), options);
}

Lafan1Query lafan1_query(const Lafan1Benchmark& bench, int64_t gap) {
  const int64_t past = bench.options.past, T = past + gap + 1;
  Lafan1Query query;
  query.gap = gap;
  query.past = past;
  query.skeleton = &bench.skeleton;
  query.local_quats = bench.test.local_quats.narrow(1, 0, T).clone();
  query.root_positions = bench.test.root_positions.narrow(1, 0, T).clone();
  query.local_quats.narrow(1, past, gap).zero_();
  query.root_positions.narrow(1, past, gap).zero_();
  return query;
}

std::vector<Lafan1GapResult> evaluate_lafan1(const Lafan1Benchmark& bench,
                                             const Lafan1Predictor& predictor) {
  std::vector<Lafan1GapResult> results;
  const int64_t past = bench.options.past, W = bench.test.size();
  const int64_t J = static_cast<int64_t>(bench.skeleton.parents.size());
  for (int64_t gap : bench.options.gaps) {
    auto pred = predictor(lafan1_query(bench, gap));
    const std::vector<int64_t> q_shape{W, gap, J, 4}, x_shape{W, gap, 3};
    if (!pred.local_quats.defined() || pred.local_quats.sizes() != q_shape ||
        !pred.root_positions.defined() || pred.root_positions.sizes() != x_shape) {
      throw core::DataError("LaFAN1 predictor for gap " + std::to_string(gap) +
                            " must return local quaternions [" + std::to_string(W) + ", " +
                            std::to_string(gap) + ", " + std::to_string(J) +
                            ", 4] and root positions [W, gap, 3]");
    }
    auto gt_q = bench.test.local_quats.narrow(1, past, gap);
    auto gt_x = bench.test.root_positions.narrow(1, past, gap);
    auto gt =
        geometry::forward_kinematics(gt_q, bench.skeleton.offsets, gt_x, bench.skeleton.parents);
    auto pr = geometry::forward_kinematics(
        pred.local_quats.to(torch::kDouble), bench.skeleton.offsets,
        pred.root_positions.to(torch::kDouble), bench.skeleton.parents);
    Lafan1GapResult r;
    r.gap = gap;
    r.windows = W;
    r.l2p = l2p(pr.global_positions, gt.global_positions, bench.position_mean, bench.position_std)
                .item<double>();
    r.l2q = l2q(pr.global_rotations, gt.global_rotations).item<double>();
    r.npss = npss(pr.global_rotations.flatten(-2), gt.global_rotations.flatten(-2)).item<double>();
    results.push_back(r);
  }
  return results;
}

Lafan1Predictor lafan1_zero_velocity() {
  return [](const Lafan1Query& q) {
    const int64_t k = q.past - 1;
    Lafan1Prediction p;
    p.local_quats = q.local_quats.narrow(1, k, 1).expand({-1, q.gap, -1, -1}).clone();
    p.root_positions = q.root_positions.narrow(1, k, 1).expand({-1, q.gap, -1}).clone();
    return p;
  };
}

Lafan1Predictor lafan1_interp() {
  return [](const Lafan1Query& q) {
    const int64_t k0 = q.past - 1, k1 = q.past + q.gap;
    // The benchmark's weights are float32 (np.linspace(..., dtype=np.float32)).
    auto w = torch::linspace(0.0, 1.0, q.gap + 2, torch::kFloat).to(torch::kDouble).narrow(0, 1, q.gap);
    auto x0 = q.root_positions.narrow(1, k0, 1), x1 = q.root_positions.narrow(1, k1, 1);
    auto q0 = q.local_quats.narrow(1, k0, 1), q1 = q.local_quats.narrow(1, k1, 1);
    const int64_t W = q.local_quats.size(0), J = q.local_quats.size(2);
    Lafan1Prediction p;
    p.root_positions = x0 + w.view({1, -1, 1}) * (x1 - x0);
    p.local_quats = benchmark_slerp(q0.expand({W, q.gap, J, 4}), q1.expand({W, q.gap, J, 4}),
                                    w.view({1, -1, 1}).expand({W, q.gap, J}));
    return p;
  };
}

std::optional<Lafan1Predictor> lafan1_baseline(const std::string& name) {
  static const std::vector<std::pair<std::string, Lafan1Predictor (*)()>> table = {
      {"zero_velocity", &lafan1_zero_velocity}, {"step", &lafan1_zero_velocity}, {"slerp", &lafan1_interp}};
  std::string lower = name;
  std::transform(lower.begin(), lower.end(), lower.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  for (const auto& [key, make] : table) {
    if (key == lower) return make();
  }
  return std::nullopt;
}

rig::RigSchema lafan1_schema(const Lafan1Skeleton& skeleton) {
  rig::RigSchema schema;
  for (size_t j = 0; j < skeleton.joint_names.size(); ++j) {
    rig::Controller c{skeleton.joint_names[j], {}};
    if (j == 0) c.attributes.push_back({"translate", rig::AttributeKind::kTranslation});
    c.attributes.push_back({"rotate", rig::AttributeKind::kRotation});
    schema.add_controller(std::move(c));
  }
  return schema;
}

namespace {

/// Where every joint's 6D rotation and the root translation live in the schema's p.
struct PoseLayout {
  std::vector<int> rotation;  ///< per joint, first slot
  int root = 0;
  int root_controller = 0;
};

PoseLayout layout_of(const Lafan1Skeleton& sk, const rig::RigSchema& schema) {
  PoseLayout layout;
  for (size_t j = 0; j < sk.joint_names.size(); ++j) {
    try {
      layout.rotation.push_back(schema.slice(sk.joint_names[j], "rotate").offset);
    } catch (const std::out_of_range&) {
      throw core::DataError("the rig has no rotation 'rotate' on LaFAN1 joint '" +
                            sk.joint_names[j] + "'");
    }
  }
  try {
    layout.root = schema.slice(sk.joint_names[0], "translate").offset;
  } catch (const std::out_of_range&) {
    throw core::DataError("the rig has no translation 'translate' on the LaFAN1 root '" +
                          sk.joint_names[0] + "'");
  }
  layout.root_controller = schema.find_controller(sk.joint_names[0]);
  return layout;
}

}  // namespace

torch::Tensor lafan1_to_pose(const torch::Tensor& local_quats, const torch::Tensor& root_positions,
                             const Lafan1Skeleton& skeleton, const rig::RigSchema& schema) {
  const auto layout = layout_of(skeleton, schema);
  auto sizes = root_positions.sizes().vec();
  sizes.back() = schema.pose_dim();
  auto pose = torch::zeros(sizes, root_positions.options());
  auto sixd = geometry::quat_to_sixd(local_quats);  // [..., J, 6]
  for (size_t j = 0; j < layout.rotation.size(); ++j) {
    pose.narrow(-1, layout.rotation[j], 6).copy_(sixd.select(-2, static_cast<int64_t>(j)));
  }
  pose.narrow(-1, layout.root, 3).copy_(root_positions);
  return pose;
}

Lafan1Predictor lafan1_from_predictor(Predictor predictor, rig::RigSchema schema,
                                      std::optional<rig::Normalizer> normalizer) {
  return [predictor = std::move(predictor), schema = std::move(schema),
          normalizer = std::move(normalizer)](const Lafan1Query& q) {
    const auto layout = layout_of(*q.skeleton, schema);
    const int64_t W = q.local_quats.size(0), T = q.local_quats.size(1);
    const int64_t J = q.local_quats.size(2);
    auto pose =
        lafan1_to_pose(q.local_quats, q.root_positions, *q.skeleton, schema).to(torch::kFloat);
    auto origin = pose.narrow(-1, layout.root, 3).narrow(1, 0, 1).clone();
    pose = rig::make_root_relative(pose, schema, layout.root_controller);
    if (normalizer) pose = normalizer->normalise(pose);
    auto keymask = torch::zeros({W, T}, torch::kBool);
    keymask.narrow(1, 0, q.past).fill_(true);
    keymask.narrow(1, T - 1, 1).fill_(true);
    auto batch = rig::make_masked_batch(pose, keymask, torch::full({W}, T, torch::kLong));
    auto out = predictor(batch, schema).to(torch::kFloat);
    if (normalizer) out = normalizer->denormalise(out);
    out = out.narrow(1, q.past, q.gap).to(torch::kDouble);
    Lafan1Prediction p;
    p.root_positions = out.narrow(-1, layout.root, 3) + origin.to(torch::kDouble);
    std::vector<torch::Tensor> rots;
    for (int64_t j = 0; j < J; ++j) rots.push_back(out.narrow(-1, layout.rotation[j], 6));
    auto quats = geometry::sixd_to_quat(torch::stack(rots, 2));  // [W, gap, J, 4]
    // 6D has no quaternion sign: continue the signs of the last context frame.
    auto with_key = torch::cat({q.local_quats.narrow(1, q.past - 1, 1), quats}, 1);
    p.local_quats = sign_continuous(with_key.transpose(0, 1)).transpose(0, 1).narrow(1, 1, q.gap);
    return p;
  };
}

}  // namespace aislib::eval
