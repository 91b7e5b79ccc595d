// Metrics (STL1, NPSS, L2P, L2Q) and the classical baselines. Golden values come from hand
// computation, a naive loop written here, and tests/metrics_reference.py (NumPy).
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <numeric>
#include <random>
#include <string>
#include <vector>

#include "aislib/eval/baselines.h"
#include "aislib/eval/evaluator.h"
#include "aislib/eval/metrics.h"
#include "aislib/geometry/rotations.h"
#include "aislib/models/builder.h"
#include "aislib/models/checkpoint.h"
#include "aislib/rig/masking.h"
#include "aislib/rig/schema.h"
#include "support.h"

using namespace aislib;
namespace fs = std::filesystem;

namespace {

/// Writes a float64 C-order .npy file (format 1.0).
void write_npy(const fs::path& path, const torch::Tensor& t) {
  auto x = t.to(torch::kDouble).contiguous();
  std::string shape = "(";
  for (int64_t i = 0; i < x.dim(); ++i) shape += std::to_string(x.size(i)) + ",";
  if (x.dim() > 1) shape.pop_back();
  shape += ")";
  std::string header = "{'descr': '<f8', 'fortran_order': False, 'shape': " + shape + ", }";
  while ((10 + header.size() + 1) % 64 != 0) header += ' ';
  header += '\n';
  std::ofstream out(path, std::ios::binary);
  out.write("\x93NUMPY\x01\x00", 8);
  const uint16_t len = static_cast<uint16_t>(header.size());
  out.write(reinterpret_cast<const char*>(&len), 2);
  out << header;
  out.write(reinterpret_cast<const char*>(x.data_ptr<double>()),
            static_cast<std::streamsize>(x.numel() * sizeof(double)));
}

/// A fresh temporary folder, removed by the destructor.
struct TempDir {
  fs::path path;
  explicit TempDir(const std::string& tag) {
    std::random_device rd;
    path = fs::temp_directory_path() / ("aislib_" + tag + "_" + std::to_string(rd()));
    fs::create_directories(path);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
};

/// Runs tests/metrics_reference.py MODE DIR and returns DIR/out.json.
nlohmann::json run_reference(const std::string& mode, const fs::path& dir) {
  const std::string script = testing::source_dir() + "/tests/metrics_reference.py";
  const std::string cmd = "/usr/bin/python3 '" + script + "' " + mode + " '" + dir.string() + "'";
  const int rc = std::system(cmd.c_str());
  INFO("command: " << cmd);
  REQUIRE(rc == 0);
  std::ifstream in(dir / "out.json");
  REQUIRE(in.good());
  return nlohmann::json::parse(in);
}

/// Each dimension's part of one sequence's STL1 by the paper's formula, loop by loop: the L1 of
/// every subsequence at its first minimising shift.
std::vector<double> naive_stl1_parts(const torch::Tensor& pred, const torch::Tensor& gt,
                                     std::vector<int64_t> keys, int64_t n) {
  auto p = pred.to(torch::kDouble).contiguous();
  auto g = gt.to(torch::kDouble).contiguous();
  auto pa = p.accessor<double, 2>();
  auto ga = g.accessor<double, 2>();
  const int64_t D = p.size(1);
  keys.push_back(0);
  keys.push_back(n - 1);
  std::sort(keys.begin(), keys.end());
  keys.erase(std::unique(keys.begin(), keys.end()), keys.end());
  std::vector<double> parts(D, 0.0);
  for (size_t i = 0; i + 1 < keys.size(); ++i) {
    const int64_t k = keys[i], L = keys[i + 1] - keys[i];
    double best = std::numeric_limits<double>::infinity();
    std::vector<double> best_parts(D, 0.0);
    for (int64_t d = -L; d <= L; ++d) {
      if (k + d < 0 || k + d + L - 1 > n - 1) continue;  // leaves the sequence
      std::vector<double> s(D, 0.0);
      for (int64_t j = 0; j < L; ++j) {
        for (int64_t c = 0; c < D; ++c) s[c] += std::abs(ga[k + j][c] - pa[k + d + j][c]);
      }
      const double total = std::accumulate(s.begin(), s.end(), 0.0);
      if (total < best) {
        best = total;
        best_parts = s;
      }
    }
    for (int64_t c = 0; c < D; ++c) parts[c] += best_parts[c] / static_cast<double>(n);
  }
  return parts;
}

/// STL1 of one sequence by the paper's formula, loop by loop.
double naive_stl1(const torch::Tensor& pred, const torch::Tensor& gt, std::vector<int64_t> keys,
                  int64_t n) {
  const auto parts = naive_stl1_parts(pred, gt, std::move(keys), n);
  return std::accumulate(parts.begin(), parts.end(), 0.0);
}

/// Keyposes of padded sequences of lengths `len`: each inner frame with probability 1 / every.
struct DrawnKeys {
  std::vector<std::vector<int64_t>> keys;  ///< per sequence, sorted
  torch::Tensor mask;                      ///< [B, N] bool
};
DrawnKeys draw_keys(const std::vector<int64_t>& len, int64_t N, unsigned every, std::mt19937& rng) {
  const int64_t B = static_cast<int64_t>(len.size());
  DrawnKeys out{std::vector<std::vector<int64_t>>(B), torch::zeros({B, N}, torch::kBool)};
  for (int64_t b = 0; b < B; ++b) {
    for (int64_t t = 1; t + 1 < len[b]; ++t) {
      if (rng() % every == 0) {
        out.keys[b].push_back(t);
        out.mask[b][t] = true;
      }
    }
  }
  return out;
}

}  // namespace

// ------------------------------------------------------------------------------------------------
// STL1

TEST_CASE("stl1 is zero for identical sequences, with padding", "[metrics]") {
  auto gt = torch::randn({3, 20, 4}, torch::kDouble);
  auto keymask = torch::zeros({3, 20}, torch::kBool);
  keymask.index_put_({torch::indexing::Slice(), 7}, true);
  auto lengths = torch::tensor(std::vector<int64_t>{20, 12, 9});
  auto pred = gt.clone();
  pred.narrow(1, 12, 8)[1].fill_(std::numeric_limits<double>::quiet_NaN());  // padding
  auto s = eval::stl1(pred, gt, keymask, lengths);
  REQUIRE(s.sizes() == torch::IntArrayRef{3});
  CHECK(s.abs().max().item<double>() == 0.0);
}

TEST_CASE("stl1 matches a hand-computed 2-subsequence example exactly", "[metrics]") {
  // Keys {0, 2, 4}: subsequences [0, 1] and [2, 3] (L = 2 each), N = 5.
  // [0, 1]: δ ∈ {0, 1, 2} (δ < 0 leaves the sequence): costs 1, 0, 2 -> 0.
  // [2, 3]: δ ∈ {-2, -1, 0, 1} (δ = 2 leaves it): costs 5, 4, 2, 2 -> 2.  STL1 = (0 + 2) / 5.
  auto gt = torch::tensor(std::vector<double>{0, 1, 2, 3, 4}, torch::kDouble).view({1, 5, 1});
  auto pred = torch::tensor(std::vector<double>{0, 0, 1, 2, 5}, torch::kDouble).view({1, 5, 1});
  auto keymask = torch::zeros({1, 5}, torch::kBool);
  keymask[0][2] = true;
  CHECK(eval::stl1(pred, gt, keymask).item<double>() == 0.4);
  // The same in float32 and padded to 7 frames with NaN, beside a longer sequence.
  auto gtp = torch::cat({gt, torch::full({1, 2, 1}, NAN, torch::kDouble)}, 1);
  auto predp = torch::cat({pred, torch::full({1, 2, 1}, NAN, torch::kDouble)}, 1);
  auto batch_gt = torch::cat({gtp, torch::zeros({1, 7, 1}, torch::kDouble)}, 0).to(torch::kFloat);
  auto batch_pred =
      torch::cat({predp, torch::ones({1, 7, 1}, torch::kDouble)}, 0).to(torch::kFloat);
  auto mask = torch::zeros({2, 7}, torch::kBool);
  mask[0][2] = true;
  mask[0][6] = true;  // on padding: ignored
  auto s = eval::stl1(batch_pred, batch_gt, mask, torch::tensor(std::vector<int64_t>{5, 7}));
  CHECK(s[0].item<float>() == Approx(0.4f).margin(1e-7));
  CHECK(s[1].item<float>() == Approx(6.0f / 7.0f).margin(1e-6));  // |0 - 1| on frames 0..5
  // Keypose index lists give the same result.
  auto from_lists = eval::stl1(pred, gt, std::vector<std::vector<int64_t>>{{0, 2, 4}});
  CHECK(from_lists.item<double>() == 0.4);
  CHECK_THROWS_WITH(eval::stl1(pred, gt, std::vector<std::vector<int64_t>>{{0, 5}}),
                    Catch::Contains("keypose 5 of sequence 0 outside [0, 4]"));
}

TEST_CASE("a prediction shifted by 2 frames inside each subsequence scores 0, plain L1 does not",
          "[metrics]") {
  // Production-style ground truth: every subsequence holds its keypose, moves snappily to the next
  // one and holds that for the last frames; the final subsequence is a held pose.
  const std::vector<int64_t> keys{0, 12, 20, 33, 40};
  const int64_t N = 41, D = 3;
  auto gt = torch::zeros({N, D}, torch::kDouble);
  auto values = torch::randn({static_cast<int64_t>(keys.size()), D}, torch::kDouble);
  for (size_t i = 0; i + 1 < keys.size(); ++i) {
    const int64_t k = keys[i], L = keys[i + 1] - k;
    const bool last = i + 2 == keys.size();
    for (int64_t j = 0; j < L; ++j) {
      const double a = last ? 0.0 : std::clamp((j - 3.0) / (L - 7.0), 0.0, 1.0);
      gt[k + j] = (1 - a) * values[i] + a * values[i + 1];
    }
  }
  gt[N - 1] = values[keys.size() - 2];
  // The prediction is late by 2 frames inside every subsequence (and still hits the keyposes).
  auto pred = gt.clone();
  for (size_t i = 0; i + 1 < keys.size(); ++i) {
    for (int64_t j = 2; j < keys[i + 1] - keys[i]; ++j) pred[keys[i] + j] = gt[keys[i] + j - 2];
  }
  auto mask = rig::keymask_from_indices(keys, N).unsqueeze(0);
  const double shift_tolerant = eval::stl1(pred.unsqueeze(0), gt.unsqueeze(0), mask).item<double>();
  const double plain = eval::l1(pred.unsqueeze(0), gt.unsqueeze(0)).item<double>();
  CHECK(shift_tolerant == Approx(0.0).margin(1e-12));
  CHECK(plain > 0.1);
}

TEST_CASE("vectorised stl1 equals the naive loop on random padded batches", "[metrics]") {
  torch::manual_seed(7);
  std::mt19937 rng(11);
  const int64_t B = 4, N = 37, D = 5;
  auto gt = torch::randn({B, N, D}, torch::kDouble);
  auto pred = gt + 0.7 * torch::randn({B, N, D}, torch::kDouble);
  // Smooth structure so that shifts matter: a cumulative sum over time.
  gt = gt.cumsum(1);
  pred = pred.cumsum(1);
  const std::vector<int64_t> len{37, 30, 11, 2};
  const auto [keys, mask] = draw_keys(len, N, 5, rng);
  auto lengths = torch::tensor(len);
  auto fast = eval::stl1(pred, gt, mask, lengths);
  // Forces one shift per chunk: the chunked path must agree.
  auto chunked = eval::stl1(pred, gt, mask, lengths, /*max_elements=*/1);
  for (int64_t b = 0; b < B; ++b) {
    const double slow =
        naive_stl1(pred[b].narrow(0, 0, len[b]), gt[b].narrow(0, 0, len[b]), keys[b], len[b]);
    INFO("sequence " << b);
    CHECK(fast[b].item<double>() == Approx(slow).epsilon(1e-12));
    CHECK(chunked[b].item<double>() == Approx(slow).epsilon(1e-12));
    CHECK(fast[b].item<double>() <= eval::l1(pred, gt, lengths)[b].item<double>() + 1e-12);
  }
}

TEST_CASE("stl1_parts: each dimension's part at STL1's shifts, adding up to STL1", "[metrics]") {
  torch::manual_seed(17);
  std::mt19937 rng(5);
  const int64_t B = 3, N = 29, D = 4;
  auto gt = torch::randn({B, N, D}, torch::kDouble).cumsum(1);
  auto pred = (gt + 0.8 * torch::randn({B, N, D}, torch::kDouble)).cumsum(1) / 2;
  const std::vector<int64_t> len{29, 20, 7};
  const auto [keys, mask] = draw_keys(len, N, 4, rng);
  auto lengths = torch::tensor(len);
  const auto parts = eval::stl1_parts(pred, gt, mask, lengths);
  CHECK(torch::equal(parts.stl1, eval::stl1(pred, gt, mask, lengths)));
  REQUIRE(parts.by_dimension.sizes() == torch::IntArrayRef({B, D}));
  for (int64_t b = 0; b < B; ++b) {
    INFO("sequence " << b);
    const auto slow =
        naive_stl1_parts(pred[b].narrow(0, 0, len[b]), gt[b].narrow(0, 0, len[b]), keys[b], len[b]);
    for (int64_t d = 0; d < D; ++d) {
      CHECK(parts.by_dimension[b][d].item<double>() == Approx(slow[d]).epsilon(1e-12));
    }
    CHECK(parts.by_dimension[b].sum().item<double>() ==
          Approx(parts.stl1[b].item<double>()).epsilon(1e-12));
  }
  // By hand: only dimension 1 is wrong, by 2 on every frame between the keyposes 0, 4 and 8,
  // which no shift can help: 2 subsequences x 3 frames x 2 over N = 9 frames.
  auto zeros = torch::zeros({1, 9, 3});
  auto off = zeros.clone();
  for (int64_t t : {1, 2, 3, 5, 6, 7}) off[0][t][1] = 2.0f;
  const auto hand =
      eval::stl1_parts(off, zeros, rig::keymask_from_indices({0, 4, 8}, 9).unsqueeze(0));
  CHECK(hand.by_dimension.scalar_type() == torch::kFloat);
  CHECK(hand.by_dimension[0][0].item<float>() == 0.0f);
  CHECK(hand.by_dimension[0][1].item<float>() == Approx(12.0 / 9.0));
  CHECK(hand.by_dimension[0][2].item<float>() == 0.0f);
  CHECK(hand.stl1[0].item<float>() == Approx(12.0 / 9.0));
}

TEST_CASE("stl1 rejects inconsistent shapes", "[metrics]") {
  auto x = torch::zeros({2, 5, 3});
  CHECK_THROWS_WITH(eval::stl1(x, torch::zeros({2, 5, 4}), torch::zeros({2, 5}, torch::kBool)),
                    Catch::Contains("pred and gt must both be [B, N, D]"));
  CHECK_THROWS_WITH(eval::stl1(x, x, torch::zeros({2, 4}, torch::kBool)),
                    Catch::Contains("keymask must be [B, N] = [2, 5]"));
  CHECK_THROWS_WITH(eval::stl1(x, x, torch::zeros({2, 5}, torch::kBool),
                               torch::tensor(std::vector<int64_t>{5, 6})),
                    Catch::Contains("lengths must lie in [1, 5]"));
}

// ------------------------------------------------------------------------------------------------
// NPSS, L2P, L2Q

TEST_CASE("npss is zero for identical inputs and matches NumPy on random inputs", "[metrics]") {
  torch::manual_seed(3);
  auto gt = torch::randn({6, 25, 8}, torch::kDouble);
  CHECK(eval::npss(gt, gt).item<double>() == 0.0);
  auto pred = gt + 0.5 * torch::randn({6, 25, 8}, torch::kDouble);
  TempDir dir("npss");
  write_npy(dir.path / "gt.npy", gt);
  write_npy(dir.path / "pred.npy", pred);
  const double expected = run_reference("npss", dir.path)["npss"].get<double>();
  const double got = eval::npss(pred, gt).item<double>();
  CHECK(got == Approx(expected).margin(1e-5));
  CHECK(got == Approx(expected).epsilon(1e-10));
  CHECK(got > 0.01);
  // Order matters: the weights are the ground truth's total power.
  CHECK(eval::npss(gt, pred).item<double>() != Approx(got).epsilon(1e-6));
}

TEST_CASE("npss over padded sequences transforms each sequence over its own frames", "[metrics]") {
  torch::manual_seed(5);
  auto gt = torch::randn({3, 12, 4}, torch::kDouble);
  auto pred = gt + 0.3 * torch::randn({3, 12, 4}, torch::kDouble);
  auto lengths = torch::tensor(std::vector<int64_t>{12, 7, 7});
  auto parts = eval::npss_parts(pred, gt, lengths);
  auto full = eval::npss_parts(pred.narrow(0, 0, 1), gt.narrow(0, 0, 1));
  auto short7 =
      eval::npss_parts(pred.narrow(0, 1, 2).narrow(1, 0, 7), gt.narrow(0, 1, 2).narrow(1, 0, 7));
  CHECK(torch::allclose(parts.emd[0], full.emd[0]));
  CHECK(torch::allclose(parts.emd.narrow(0, 1, 2), short7.emd));
  CHECK(torch::allclose(parts.weight.narrow(0, 1, 2), short7.weight));
  // Accumulating the two groups equals the batched value.
  eval::NpssAccumulator acc;
  acc.add(full);
  acc.add(short7);
  CHECK(acc.value() == Approx(eval::npss(pred, gt, lengths).item<double>()).epsilon(1e-12));
  CHECK(std::isnan(eval::NpssAccumulator().value()));
  // A zero ground-truth dimension carries no weight instead of producing NaN.
  auto gz = gt.clone();
  gz.select(2, 0).zero_();
  CHECK(std::isfinite(eval::npss(pred, gz, lengths).item<double>()));
}

TEST_CASE("l2p and l2q match NumPy on random inputs", "[metrics]") {
  torch::manual_seed(9);
  const int64_t B = 5, T = 7, J = 4;
  auto gt_pos = 50 * torch::randn({B, T, J, 3}, torch::kDouble);
  auto pred_pos = gt_pos + 3 * torch::randn({B, T, J, 3}, torch::kDouble);
  auto mean = torch::randn({J * 3}, torch::kDouble) * 10;
  auto std = torch::rand({J * 3}, torch::kDouble) * 20 + 1;
  auto gt_q = geometry::quat_normalize(torch::randn({B, T, J, 4}, torch::kDouble));
  auto pred_q = geometry::quat_normalize(gt_q + 0.2 * torch::randn({B, T, J, 4}, torch::kDouble));
  CHECK(eval::l2p(gt_pos, gt_pos, mean, std).item<double>() == 0.0);
  CHECK(eval::l2q(gt_q, gt_q).item<double>() == 0.0);
  TempDir dir("l2");
  write_npy(dir.path / "gt_pos.npy", gt_pos);
  write_npy(dir.path / "pred_pos.npy", pred_pos);
  write_npy(dir.path / "mean.npy", mean);
  write_npy(dir.path / "std.npy", std);
  write_npy(dir.path / "gt_q.npy", gt_q);
  write_npy(dir.path / "pred_q.npy", pred_q);
  auto ref = run_reference("l2", dir.path);
  CHECK(eval::l2p(pred_pos, gt_pos, mean, std).item<double>() ==
        Approx(ref["l2p"].get<double>()).margin(1e-5).epsilon(1e-10));
  CHECK(eval::l2q(pred_q, gt_q).item<double>() ==
        Approx(ref["l2q"].get<double>()).margin(1e-5).epsilon(1e-10));
  // No sign fix: q and -q are far apart for L2Q.
  CHECK(eval::l2q(-gt_q, gt_q).item<double>() == Approx(2.0 * std::sqrt(double(J))));
  CHECK_THROWS_WITH(eval::l2p(pred_pos, gt_pos, mean.narrow(0, 0, 3), std),
                    Catch::Contains("mean and std must hold J*3 = 12 values"));
}

// ------------------------------------------------------------------------------------------------
// Baselines

namespace {

rig::RigSchema translate_rotate_rig() {
  return rig::RigSchema({{"root",
                          {{"translate", rig::AttributeKind::kTranslation},
                           {"rotate", rig::AttributeKind::kRotation}}},
                         {"smile", {{"amount", rig::AttributeKind::kScalar}}}});
}

/// Rotation by `deg` degrees about Z, as 6D.
torch::Tensor sixd_about_z(double deg) {
  auto aa = torch::tensor(std::vector<double>{0, 0, deg * M_PI / 180}, torch::kDouble);
  return geometry::matrix_to_sixd(geometry::axis_angle_to_matrix(aa));
}

}  // namespace

TEST_CASE("every baseline reproduces the keyposes and holds padding", "[baselines]") {
  torch::manual_seed(1);
  const int64_t B = 2, N = 9;
  auto schema = translate_rotate_rig();
  auto poses = torch::randn({B, N, schema.pose_dim()}, torch::kDouble);
  for (int64_t b = 0; b < B; ++b) {
    for (int64_t t = 0; t < N; ++t) {
      auto q = geometry::quat_normalize(torch::randn({4}, torch::kDouble));
      poses[b][t].narrow(0, 3, 6).copy_(geometry::quat_to_sixd(q));
    }
  }
  auto keymask = torch::zeros({B, N}, torch::kBool);
  keymask[0][4] = true;
  keymask[1][2] = true;
  auto lengths = torch::tensor(std::vector<int64_t>{9, 6});
  auto batch = rig::make_masked_batch(poses, keymask, lengths);
  for (const auto& name : eval::baseline_names()) {
    INFO("baseline " << name);
    auto out = eval::make_baseline(name)(batch, schema);
    REQUIRE(out.sizes() == poses.sizes());
    for (auto [b, t] :
         std::vector<std::pair<int, int>>{{0, 0}, {0, 4}, {0, 8}, {1, 0}, {1, 2}, {1, 5}}) {
      CHECK(torch::equal(out[b][t], poses[b][t]));
    }
    CHECK(torch::equal(out[1].narrow(0, 6, 3), poses[1][5].expand({3, -1})));  // padding
    CHECK(torch::isfinite(out).all().item<bool>());
  }
}

TEST_CASE("step, linear and slerp baselines match hand values", "[baselines]") {
  auto schema = translate_rotate_rig();
  const int64_t N = 5;
  auto poses = torch::zeros({1, N, schema.pose_dim()}, torch::kDouble);
  // Keys 0 and 4: translation 0 -> (4, 8, -4), rotation 0° -> 90° about Z, scalar 1 -> 3.
  poses[0][0].narrow(0, 3, 6).copy_(sixd_about_z(0));
  poses[0][4].narrow(0, 0, 3).copy_(torch::tensor(std::vector<double>{4, 8, -4}, torch::kDouble));
  poses[0][4].narrow(0, 3, 6).copy_(sixd_about_z(90));
  poses[0][0][9] = 1.0;
  poses[0][4][9] = 3.0;
  auto batch = rig::make_masked_batch(poses, torch::zeros({1, N}, torch::kBool),
                                      torch::tensor(std::vector<int64_t>{N}));
  auto step = eval::zero_velocity(batch);
  CHECK(torch::equal(step[0][3], poses[0][0]));
  auto lin = eval::linear(batch);
  CHECK(lin[0][1][0].item<double>() == 1.0);
  CHECK(lin[0][3][1].item<double>() == 6.0);
  CHECK(lin[0][2][9].item<double>() == 2.0);
  auto sl = eval::slerp(batch, schema);
  CHECK(torch::allclose(sl[0][2].narrow(0, 0, 3), lin[0][2].narrow(0, 0, 3)));
  CHECK(sl[0][2][9].item<double>() == 2.0);
  for (int t = 1; t < 4; ++t) {
    INFO("frame " << t);
    CHECK(torch::allclose(sl[0][t].narrow(0, 3, 6), sixd_about_z(22.5 * t), 1e-9, 1e-9));
  }
  // Linear 6D is not a rotation half-way; SLERP is.
  CHECK_FALSE(torch::allclose(lin[0][2].narrow(0, 3, 6), sixd_about_z(45), 1e-3, 1e-3));
  CHECK_THROWS_WITH(
      eval::slerp(batch, rig::RigSchema({{"a", {{"t", rig::AttributeKind::kScalar}}}})),
      Catch::Contains("the schema has pose_dim 1 but the batch has D = 10"));
}

TEST_CASE("spline baseline: Hermite values, no overshoot, flat extrema, exact on lines",
          "[baselines]") {
  const int64_t N = 13;
  auto lengths = torch::tensor(std::vector<int64_t>{N});
  SECTION("two keys with auto tangents give the smoothstep ease") {
    auto p = torch::zeros({1, N, 1}, torch::kDouble);
    p[0][N - 1][0] = 1.0;
    auto batch = rig::make_masked_batch(p, torch::zeros({1, N}, torch::kBool), lengths);
    auto out = eval::spline(batch);
    for (int64_t t = 0; t < N; ++t) {
      const double s = t / 12.0;
      CHECK(out[0][t][0].item<double>() == Approx(3 * s * s - 2 * s * s * s).margin(1e-12));
    }
  }
  SECTION("keys on a line: clamped reproduces it, auto only eases the end segments") {
    auto p = (torch::arange(N, torch::kDouble) * 0.5 - 1).view({1, N, 1});
    auto keys = rig::keymask_from_indices({0, 3, 6, 9, 12}, N).unsqueeze(0);
    auto batch = rig::make_masked_batch(p, keys, lengths);
    auto clamped = eval::spline(batch, {eval::TangentMode::kClamped});
    CHECK(torch::allclose(clamped, p, 1e-12, 1e-12));
    auto automatic = eval::spline(batch);
    CHECK(torch::allclose(automatic.narrow(1, 3, 7), p.narrow(1, 3, 7), 1e-12, 1e-12));
    CHECK(automatic[0][1][0].item<double>() < p[0][1][0].item<double>());  // eases out of key 0
  }
  SECTION("auto tangents never overshoot and are flat at extrema") {
    auto values = std::vector<double>{0, 0.9, 1.0, -0.5, -0.4, 2.0};
    std::vector<int64_t> key_frames{0, 2, 5, 6, 9, 12};
    auto p = torch::zeros({1, N, 1}, torch::kDouble);
    for (size_t i = 0; i < key_frames.size(); ++i) p[0][key_frames[i]][0] = values[i];
    auto keys = rig::keymask_from_indices(key_frames, N).unsqueeze(0);
    auto out = eval::spline(rig::make_masked_batch(p, keys, lengths));
    for (size_t i = 0; i + 1 < key_frames.size(); ++i) {
      const double lo = std::min(values[i], values[i + 1]), hi = std::max(values[i], values[i + 1]);
      for (int64_t t = key_frames[i]; t <= key_frames[i + 1]; ++t) {
        INFO("frame " << t);
        CHECK(out[0][t][0].item<double>() >= lo - 1e-12);
        CHECK(out[0][t][0].item<double>() <= hi + 1e-12);
      }
    }
    // Key 5 (value 1.0) is a maximum: flat tangent, so frame 4 sits very close below it.
    const double below = out[0][4][0].item<double>();
    CHECK(below < 1.0);
    CHECK(below > 0.97);
    // The clamped variant does overshoot around that extremum (smooth slope through it).
    auto clamped =
        eval::spline(rig::make_masked_batch(p, keys, lengths), {eval::TangentMode::kClamped});
    CHECK(clamped[0][4][0].item<double>() > 1.1);
  }
  SECTION("incoming tangents: the last context frame's velocity, then the transition's secant") {
    // The LaFAN1 layout: keys 0..3 on p = t^2 / 2 (context), then the target at frame 12 with
    // value 20. The segment 3 -> 12 leaves frame 3 at the incoming slope p3 - p2 = 2.5 and
    // reaches 12 at its own secant (20 - 4.5) / 9; by hand, the Hermite basis at s = (t - 3) / 9.
    auto p = torch::zeros({1, N, 1}, torch::kDouble);
    for (int64_t t = 0; t < 4; ++t) p[0][t][0] = t * t / 2.0;
    p[0][12][0] = 20.0;
    auto keys = rig::keymask_from_indices({0, 1, 2, 3, 12}, N).unsqueeze(0);
    auto out =
        eval::spline(rig::make_masked_batch(p, keys, lengths), {eval::TangentMode::kIncoming});
    const double m0 = 2.5, m1 = (20.0 - 4.5) / 9.0;
    for (int64_t t = 4; t < 12; ++t) {
      const double s = (t - 3) / 9.0, s2 = s * s, s3 = s2 * s;
      const double ref = (2 * s3 - 3 * s2 + 1) * 4.5 + (s3 - 2 * s2 + s) * 9 * m0 +
                         (-2 * s3 + 3 * s2) * 20.0 + (s3 - s2) * 9 * m1;
      INFO("frame " << t);
      CHECK(out[0][t][0].item<double>() == Approx(ref).margin(1e-12));
    }
    // Frame 4 continues the context's velocity: about p3 + 2.5 (the cubic terms are small).
    CHECK(out[0][4][0].item<double>() == Approx(4.5 + 2.5).margin(0.3));
    // The first key takes the slope to the next key: keys 0 and 12 alone give a straight line
    // out of 0 (tangent = secant at both ends), i.e. linear interpolation.
    auto two = rig::keymask_from_indices({0, 12}, N).unsqueeze(0);
    auto line =
        eval::spline(rig::make_masked_batch(p, two, lengths), {eval::TangentMode::kIncoming});
    for (int64_t t = 0; t <= 12; ++t)
      CHECK(line[0][t][0].item<double>() == Approx(20.0 * t / 12).margin(1e-12));
  }
}

TEST_CASE("spline_blender: Blender's AUTO_CLAMPED Bezier, by hand", "[baselines]") {
  const int64_t N = 11;
  auto lengths = torch::tensor(std::vector<int64_t>{N});
  const eval::SplineOptions blender{eval::TangentMode::kBlender};
  SECTION("keys 0, 4, 10 at 0, 2, 3: a mean-secant handle at the middle key, flat ends") {
    auto p = torch::zeros({1, N, 1}, torch::kDouble);
    p[0][4][0] = 2.0;
    p[0][10][0] = 3.0;
    auto keys = rig::keymask_from_indices({0, 4, 10}, N).unsqueeze(0);
    auto out = eval::spline(rig::make_masked_batch(p, keys, lengths), blender);
    // Key 4: slope (2/4 + 1/6) / 2 = 1/3; its left handle reaches 4 / 2.5614 frames back. Segment
    // 0 -> 4: x control points 0, 4/2.5614, 4 - 4/2.5614, 4 are symmetric, so frame 2 is u = 1/2,
    // where y = (0 + 3 * 0 + 3 * (2 - (1/3) * 4/2.5614) + 2) / 8.
    const double x_extent = 4 / 2.5614;
    CHECK(out[0][2][0].item<double>() == Approx((3 * (2 - x_extent / 3) + 2) / 8).margin(1e-9));
    for (int64_t t : {0, 4, 10}) CHECK(out[0][t][0].item<double>() == p[0][t][0].item<double>());
    for (int64_t t = 1; t < N; ++t)
      CHECK(out[0][t][0].item<double>() >= out[0][t - 1][0].item<double>());
  }
  SECTION("flat at an extremum; a handle is cut at its neighbour's value, so no overshoot") {
    // Keys 0, 4, 8: every segment's x control points are symmetric (0, 4/2.5614, 4 - 4/2.5614,
    // 4), so the segment's midpoint frame is u = 1/2, where y = (y0 + 3 y1 + 3 y2 + y3) / 8.
    const double x_extent = 4 / 2.5614;
    auto run = [&](double v4, double v8) {
      auto p = torch::zeros({1, 9, 1}, torch::kDouble);
      p[0][4][0] = v4;
      p[0][8][0] = v8;
      auto keys = rig::keymask_from_indices({0, 4, 8}, 9).unsqueeze(0);
      return eval::spline(rig::make_masked_batch(p, keys, torch::tensor(std::vector<int64_t>{9})),
                          blender);
    };
    auto peak = run(1.0, 0.0);  // key 4 is a maximum: flat handles
    CHECK(peak[0][2][0].item<double>() == Approx((3 * 1.0 + 1.0) / 8).margin(1e-9));
    CHECK(peak[0][6][0].item<double>() == Approx((1.0 + 3 * 1.0) / 8).margin(1e-9));
    // 0 -> 1 -> 1.02: the mean secant (1/4 + 0.02/4) / 2 = 0.1275 would carry key 4's right handle
    // to 1 + 0.1275 x_extent > 1.02, so it is cut to 1.02 and the left handle re-aligned: slope
    // 0.02 / x_extent.
    auto cut = run(1.0, 1.02);
    const double slope = 0.02 / x_extent;
    CHECK(cut[0][2][0].item<double>() == Approx((3 * (1 - slope * x_extent) + 1) / 8).margin(1e-9));
    CHECK(cut[0][6][0].item<double>() == Approx((1 + 3 * 1.02 + 3 * 1.02 + 1.02) / 8).margin(1e-9));
    for (int64_t t = 4; t <= 8; ++t) {
      CHECK(cut[0][t][0].item<double>() >= 1.0 - 1e-12);
      CHECK(cut[0][t][0].item<double>() <= 1.02 + 1e-12);
    }
  }
}

TEST_CASE("baselines are found by name, case-insensitively, with a list of names on error",
          "[baselines]") {
  CHECK(eval::baseline_names() == std::vector<std::string>{"zero_velocity", "linear", "slerp",
                                                           "spline", "spline_clamped",
                                                           "spline_incoming", "spline_blender"});
  auto p = torch::arange(5, torch::kDouble).view({1, 5, 1});
  auto batch = rig::make_masked_batch(p, torch::zeros({1, 5}, torch::kBool),
                                      torch::tensor(std::vector<int64_t>{5}));
  rig::RigSchema schema({{"a", {{"t", rig::AttributeKind::kScalar}}}});
  CHECK(torch::equal(eval::make_baseline("STEP")(batch, schema), eval::zero_velocity(batch)));
  CHECK(torch::equal(eval::make_baseline("Linear")(batch, schema), p));
  CHECK_THROWS_WITH(eval::make_baseline("cubic"),
                    "unknown baseline 'cubic' (known: zero_velocity, linear, slerp, spline, "
                    "spline_clamped, spline_incoming, spline_blender, step)");
}

// ------------------------------------------------------------------------------------------------
// Evaluator

TEST_CASE("evaluate_sequences averages per-sequence STL1 and pools NPSS, whatever the batching",
          "[metrics]") {
  torch::manual_seed(21);
  rig::RigSchema schema({{"a", {{"t", rig::AttributeKind::kTranslation}}},
                         {"b", {{"s", rig::AttributeKind::kScalar}}}});
  std::vector<eval::EvalSequence> seqs;
  const std::vector<int64_t> lengths{17, 9, 17, 30};
  for (size_t i = 0; i < lengths.size(); ++i) {
    seqs.push_back({"seq" + std::to_string(i),
                    torch::randn({lengths[i], 4}).cumsum(0),
                    {lengths[i] / 3, lengths[i] / 2}});
  }
  auto predictor = eval::make_baseline("spline");
  eval::EvalOptions one, many;
  one.batch_size = 1;
  many.batch_size = 3;
  auto a = eval::evaluate_sequences(seqs, predictor, schema, one);
  auto b = eval::evaluate_sequences(seqs, predictor, schema, many);
  CHECK(a.sequences == 4);
  CHECK(a.frames == 17 + 9 + 17 + 30);
  CHECK(a.keyposes == 4 * 4);
  CHECK(a.stl1 == Approx(b.stl1).epsilon(1e-12));
  CHECK(a.npss == Approx(b.npss).epsilon(1e-12));
  // By hand: every sequence alone, then the mean (STL1) and the pooled weights (NPSS).
  double stl1_sum = 0;
  eval::NpssAccumulator acc;
  for (const auto& s : seqs) {
    auto gt = s.pose.unsqueeze(0);
    const int64_t n = s.pose.size(0);
    auto batch = rig::make_masked_batch(gt, rig::keymask_from_indices(s.keys, n).unsqueeze(0),
                                        torch::tensor(std::vector<int64_t>{n}));
    auto pred = predictor(batch, schema).to(torch::kDouble);
    stl1_sum += eval::stl1(pred, gt.to(torch::kDouble), batch.keymask).item<double>();
    acc.add(eval::npss_parts(pred, gt.to(torch::kDouble)));
  }
  CHECK(a.stl1 == Approx(stl1_sum / 4).epsilon(1e-12));
  CHECK(a.npss == Approx(acc.value()).epsilon(1e-12));
  CHECK(a.stl1 > 0);
  CHECK(a.stl1 <= a.l1);
  seqs[1].keys.push_back(9);
  CHECK_THROWS_WITH(eval::evaluate_sequences(seqs, predictor, schema),
                    "evaluation sequence 'seq1': keypose 9 outside [0, 8]");
  seqs[1].pose = torch::zeros({9, 5});
  CHECK_THROWS_WITH(eval::evaluate_sequences(seqs, predictor, schema),
                    "evaluation sequence 'seq1' must be [N, 4] (the rig's D)");
}

TEST_CASE("stl1_by_controller: the controllers' parts of STL1, a runaway one first", "[metrics]") {
  torch::manual_seed(31);
  rig::RigSchema schema(
      {{"body", {{"t", rig::AttributeKind::kTranslation}, {"u", rig::AttributeKind::kScalar}}},
       {"prop", {{"s", rig::AttributeKind::kScalar}}}});
  std::vector<eval::EvalSequence> seqs;
  for (int64_t n : {23, 31}) {
    auto pose = torch::randn({n, 5}).cumsum(0) * 0.1;
    // The prop swings far between the keyposes: it dominates every interpolation's error.
    pose.select(1, 4).copy_(1000 * torch::sin(torch::arange(n, torch::kFloat) / 2));
    seqs.push_back({"s" + std::to_string(n), pose, {n / 3, 2 * n / 3}});
  }
  const auto scores = eval::evaluate_sequences(seqs, eval::make_baseline("linear"), schema);
  REQUIRE(scores.stl1_by_dimension.size() == 5);
  double sum = 0;
  for (double v : scores.stl1_by_dimension) sum += v;
  CHECK(sum == Approx(scores.stl1).epsilon(1e-12));
  const auto parts = eval::stl1_by_controller(scores, schema);
  REQUIRE(parts.size() == 2);
  CHECK(parts[0].controller == "prop");
  CHECK(parts[0].stl1 == Approx(scores.stl1_by_dimension[4]));
  CHECK(parts[1].controller == "body");
  CHECK(parts[1].stl1 == Approx(scores.stl1_by_dimension[0] + scores.stl1_by_dimension[1] +
                                scores.stl1_by_dimension[2] + scores.stl1_by_dimension[3]));
  CHECK(parts[0].share > 0.99);
  CHECK(parts[0].share + parts[1].share == Approx(1.0));
  CHECK(parts[0].share == Approx(parts[0].stl1 / scores.stl1).epsilon(1e-9));
  rig::RigSchema other({{"a", {{"s", rig::AttributeKind::kScalar}}}});
  CHECK_THROWS_WITH(eval::stl1_by_controller(scores, other),
                    Catch::Contains("the scores have 5 dimensions but the rig has D = 1"));
}

TEST_CASE("a checkpoint is evaluated like a baseline, in its own rig", "[metrics]") {
  const auto config =
      models::load_model_config(testing::source_dir() + "/experiments/model_tiny.yaml");
  const auto schema = models::schema_from_config(config.rig);
  torch::manual_seed(4);
  auto model = models::build_model(config, schema);
  model->eval();
  TempDir dir("ckpt");
  const auto path = (dir.path / "tiny.ckpt").string();
  models::save_checkpoint(path, *model, config, schema);
  const auto subject = eval::make_subject(path);
  CHECK(subject.label == "tiny.ckpt");
  CHECK(subject.baseline.empty());
  REQUIRE(subject.schema.has_value());
  CHECK(*subject.schema == schema);
  CHECK_FALSE(subject.normalizer.has_value());

  std::vector<eval::EvalSequence> seqs;
  for (int64_t n : {20, 13}) {
    seqs.push_back({"s" + std::to_string(n), torch::randn({n, schema.pose_dim()}), {5, 9}});
  }
  const auto scores = eval::evaluate_sequences(seqs, subject.predictor, schema);
  // The model run directly, sequence by sequence.
  double stl1_sum = 0;
  torch::NoGradGuard no_grad;
  for (const auto& s : seqs) {
    const int64_t n = s.pose.size(0);
    auto batch = rig::make_masked_batch(s.pose.unsqueeze(0),
                                        rig::keymask_from_indices(s.keys, n).unsqueeze(0),
                                        torch::tensor(std::vector<int64_t>{n}));
    auto pred = model->forward(batch).p_pred.to(torch::kDouble);
    stl1_sum +=
        eval::stl1(pred, s.pose.unsqueeze(0).to(torch::kDouble), batch.keymask).item<double>();
  }
  CHECK(scores.stl1 == Approx(stl1_sum / 2).epsilon(1e-5));
  CHECK(scores.stl1 > 0);
  CHECK_THROWS_WITH(eval::make_subject("baseline:cubic"),
                    Catch::Contains("unknown baseline 'cubic'"));
  CHECK_THROWS(eval::make_subject((dir.path / "missing.ckpt").string()));
}
