// The uncertainty-weighted L1 of the paper, by hand.
#include <cmath>
#include <limits>

#include "aislib/train/loss.h"
#include "support.h"

using namespace aislib::train;

namespace {
// B = 2, N = 3, D = 4. pred = 0 and gt holds the absolute errors; sequence 1 has 2 real frames,
// its padding frame holds NaN, which must not leak.
//   b0 t0: [1,0,0,0]  b0 t1: [0,4,0,0]  b0 t2: [0,0,1,2]
//   b1 t0: [2,0,0,0]  b1 t1: [1,1,1,1]  b1 t2: padding
struct LossExample {
  torch::Tensor pred, gt, valid, keymask, sigma;
};
LossExample example() {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  LossExample e;
  e.gt = torch::tensor(std::vector<float>{1, 0, 0, 0, 0, 4, 0, 0, 0,   0,   1,   2,  //
                                          2, 0, 0, 0, 1, 1, 1, 1, nan, nan, nan, nan})
             .view({2, 3, 4});
  e.pred = torch::zeros({2, 3, 4});
  e.pred[1][2].fill_(nan);
  e.valid = torch::tensor({1, 1, 1, 1, 1, 0}).view({2, 3}).to(torch::kBool);
  e.keymask = torch::tensor({1, 0, 0, 1, 0, 0}).view({2, 3}).to(torch::kBool);
  e.sigma = torch::tensor({1.0f, 2.0f, 0.5f, 1.0f});
  return e;
}
}  // namespace

TEST_CASE("uncertainty L1 matches a hand-computed 2x3x4 example", "[loss]") {
  auto e = example();
  // 1/(2 sigma^2) = [0.5, 0.125, 2, 0.5]; sum_d log(1 + sigma^2) = log(2*5*1.25*2) = log 25.
  // Weighted errors per frame: 0.5, 0.5, 2+1 = 3, 1, 0.5+0.125+2+0.5 = 3.125.
  auto all =
      uncertainty_l1(e.pred, e.gt, e.sigma, loss_frame_mask(e.valid, e.keymask, LossFrames::kAll));
  CHECK(all.item<double>() == Approx(8.125 / 5 + std::log(25.0)).epsilon(1e-6));
  // Non-keyposes: b0 t1, b0 t2, b1 t1.
  auto inner = uncertainty_l1(e.pred, e.gt, e.sigma,
                              loss_frame_mask(e.valid, e.keymask, LossFrames::kNonKeyposes));
  CHECK(inner.item<double>() == Approx(6.625 / 3 + std::log(25.0)).epsilon(1e-6));
  // Plain L1: per-frame sums 1, 4, 3, 2, 4.
  auto l1 = frame_l1(e.pred, e.gt, loss_frame_mask(e.valid, e.keymask, LossFrames::kAll));
  CHECK(l1.item<double>() == Approx(14.0 / 5).epsilon(1e-6));

  PoseLoss module(PoseLossOptions(4).frames(LossFrames::kNonKeyposes));
  {
    torch::NoGradGuard g;
    module->sigma.copy_(e.sigma);
  }
  CHECK(module->forward(e.pred, e.gt, e.valid, e.keymask).item<double>() ==
        Approx(inner.item<double>()));
  PoseLoss plain(PoseLossOptions(4).weighting(LossWeighting::kNone));
  CHECK(plain->forward(e.pred, e.gt, e.valid, e.keymask).item<double>() == Approx(2.8));
  CHECK(plain->parameters().empty());
  CHECK(plain->sigma_parameters().empty());
}

TEST_CASE("sigma starts at 1, is the only parameter, and receives the analytic gradient",
          "[loss]") {
  auto e = example();
  PoseLoss loss(PoseLossOptions(4));
  CHECK(torch::equal(loss->sigma, torch::ones({4})));
  REQUIRE(loss->parameters().size() == 1);
  REQUIRE(loss->sigma_parameters().size() == 1);
  CHECK(loss->sigma_parameters()[0].is_same(loss->sigma));
  {
    torch::NoGradGuard g;
    loss->sigma.copy_(e.sigma);
  }
  loss->forward(e.pred, e.gt, e.valid, e.keymask).backward();
  // dL/dsigma_d = -mean_t|e_td| / sigma_d^3 + 2 sigma_d / (1 + sigma_d^2), means over 5 frames
  // 0.8, 1.0, 0.4, 0.6: [-0.8 + 1, -0.125 + 0.8, -3.2 + 0.8, -0.6 + 1].
  auto want = torch::tensor({0.2f, 0.675f, -2.4f, 0.4f});
  CHECK(torch::allclose(loss->sigma.grad(), want, 1e-5, 1e-6));
}

TEST_CASE("log(1 + sigma^2) keeps the loss non-negative, even as sigma shrinks", "[loss]") {
  auto e = example();
  const auto frames = loss_frame_mask(e.valid, e.keymask, LossFrames::kAll);
  // Perfect predictions: a log(sigma^2) regulariser would reward sigma -> 0 without bound.
  auto sigma = torch::full({4}, 1.0f, torch::requires_grad());
  torch::optim::Adam adam({sigma}, torch::optim::AdamOptions(0.1));
  double last = 1e9;
  for (int step = 0; step < 300; ++step) {
    auto l = uncertainty_l1(e.gt.nan_to_num(), e.gt.nan_to_num(), sigma, frames);
    CHECK(l.item<double>() >= 0);
    last = l.item<double>();
    adam.zero_grad();
    l.backward();
    adam.step();
  }
  CHECK(last < 0.1);  // from 4 log 2 = 2.77
  for (double s : {1e-3, 0.1, 1.0, 10.0, -3.0}) {
    auto l = uncertainty_l1(e.pred, e.gt, torch::full({4}, static_cast<float>(s)), frames);
    CHECK(l.item<double>() >= 0);
  }
}

TEST_CASE("loss shape errors name the shapes; no counted frame gives 0", "[loss]") {
  auto e = example();
  CHECK_THROWS_WITH(frame_l1(e.pred, e.gt.narrow(2, 0, 3), e.valid),
                    "loss: pred and gt must be the same [B, N, D], got [2, 3, 4] and [2, 3, 3]");
  CHECK_THROWS_WITH(uncertainty_l1(e.pred, e.gt, torch::ones({3}), e.valid),
                    "loss: sigma must be [D] = [4], got [3]");
  auto none = torch::zeros({2, 3}, torch::kBool);
  CHECK(frame_l1(e.pred, e.gt, none).item<double>() == 0);
}

TEST_CASE("NaN on padding frames reaches neither the loss nor the gradients", "[loss]") {
  auto e = example();
  auto pred = e.pred.clone().requires_grad_(true);
  PoseLoss loss(PoseLossOptions(4));
  auto l = loss->forward(pred, e.gt, e.valid, e.keymask);
  l.backward();
  CHECK(std::isfinite(l.item<double>()));
  CHECK(torch::isfinite(loss->sigma.grad()).all().item<bool>());
  CHECK(torch::isfinite(pred.grad()).all().item<bool>());
  CHECK(pred.grad()[1][2].abs().sum().item<double>() == 0);
}

TEST_CASE("the fused uncertainty L1 equals the formula in double, value and gradients", "[loss]") {
  torch::manual_seed(21);
  const int64_t b = 3, n = 50, d = 37;
  const ThreadsRestored restore_threads;
  for (int threads : {1, 2}) {
    at::set_num_threads(threads);
    auto pred = torch::randn({b, n, d}, torch::requires_grad());
    auto gt = torch::randn({b, n, d});
    gt[2].narrow(0, 40, 10).fill_(std::numeric_limits<float>::quiet_NaN());  // padding
    auto mask = torch::rand({b, n}) < 0.7;
    mask[2].narrow(0, 40, 10).fill_(false);
    auto sigma = (torch::rand({d}) + 0.5).requires_grad_(true);
    auto l = uncertainty_l1(pred, gt, sigma, mask);
    const auto grads = torch::autograd::grad({l * 3.0}, {pred, sigma});

    auto pd = pred.detach().to(torch::kDouble).requires_grad_(true);
    auto sd = sigma.detach().to(torch::kDouble).requires_grad_(true);
    auto m = mask.unsqueeze(-1);
    auto err = torch::where(m, pd - gt.to(torch::kDouble), torch::zeros({}, torch::kDouble)).abs();
    auto per_frame = (err / (2 * sd * sd) + torch::log1p(sd * sd)).sum(-1);
    auto ref = torch::where(mask, per_frame, torch::zeros({}, torch::kDouble)).sum() /
               mask.sum().to(torch::kDouble);
    const auto ref_grads = torch::autograd::grad({ref * 3.0}, {pd, sd});
    INFO("threads " << threads);
    CHECK(std::abs(l.item<double>() - ref.item<double>()) < 1e-5 * ref.item<double>());
    CHECK((grads[0].to(torch::kDouble) - ref_grads[0]).abs().max().item<double>() < 1e-7);
    CHECK((grads[1].to(torch::kDouble) - ref_grads[1]).abs().max().item<double>() < 1e-5);
  }
}

TEST_CASE("sequence reduction: each sequence's mean over its frames, then the mean over sequences",
          "[loss]") {
  // The example's plain-L1 frame losses (sum over D): b0 = 1, 4, 3; b1 = 2, 4 (t2 padding).
  auto e = example();
  const auto all = loss_frame_mask(e.valid, e.keymask, LossFrames::kAll);
  CHECK(frame_l1(e.pred, e.gt, all).item<double>() == Approx((1 + 4 + 3 + 2 + 4) / 5.0));
  CHECK(frame_l1(e.pred, e.gt, all, LossReduction::kSequences).item<double>() ==
        Approx(((1 + 4 + 3) / 3.0 + (2 + 4) / 2.0) / 2.0));
  // Non-keyposes: b0 counts t1, t2 (4, 3), b1 counts t1 (4).
  const auto between = loss_frame_mask(e.valid, e.keymask, LossFrames::kNonKeyposes);
  CHECK(frame_l1(e.pred, e.gt, between, LossReduction::kSequences).item<double>() ==
        Approx((3.5 + 4.0) / 2.0));
  // Uncertainty: per frame sum_d |e| / (2 sigma_d^2) + log(1 + sigma_d^2), averaged per sequence.
  const double logs = std::log(2.0) + std::log(5.0) + std::log(1.25) + std::log(2.0);
  const double b0 = (0.5 + 4.0 / 8 + (1.0 / 0.5 + 2.0 / 2)) / 3.0 + logs;
  const double b1 = (2.0 / 2 + (0.5 + 1.0 / 8 + 1.0 / 0.5 + 0.5)) / 2.0 + logs;
  CHECK(uncertainty_l1(e.pred, e.gt, e.sigma, all, LossReduction::kSequences).item<double>() ==
        Approx((b0 + b1) / 2.0).epsilon(1e-6));
  // The module (sigma = 1 at the start): b1's frames weigh 1/(2*2), b0's 1/(2*3), so
  // d/dpred = -weight / (2 sigma^2) where pred < gt; NaN padding stays out.
  auto pred = e.pred.clone().requires_grad_(true);
  PoseLoss loss(PoseLossOptions(4).reduction(LossReduction::kSequences));
  auto l = loss->forward(pred, e.gt, e.valid, e.keymask);
  CHECK(l.item<double>() == Approx(((0.5 + 2 + 1.5) / 3 + (1 + 2) / 2.0) / 2 + 4 * std::log(2.0)));
  l.backward();
  CHECK(torch::isfinite(pred.grad()).all().item<bool>());
  CHECK(pred.grad()[1][0][0].item<double>() == Approx(-0.25 / 2.0));
  CHECK(pred.grad()[0][1][1].item<double>() == Approx(-(1.0 / 6.0) / 2.0));
  // The weights sum to 1; a sequence with no counted frame is left out of the mean.
  auto none = between.clone();
  none[1].fill_(false);
  const auto w = frame_weights(none, LossReduction::kSequences);
  CHECK(w.sum().item<double>() == Approx(1.0));
  CHECK(frame_l1(e.pred, e.gt, none, LossReduction::kSequences).item<double>() == Approx(3.5));
  CHECK(loss_units(none, LossReduction::kSequences).sum().item<int64_t>() == 1);
  CHECK(loss_units(none, LossReduction::kFrames).sum().item<int64_t>() == 2);
  CHECK(frame_weights(torch::zeros({2, 3}, torch::kBool), LossReduction::kSequences).sum().item<double>() == 0);
}

TEST_CASE("inverse-length reduction: each sequence's mean weighted by 1 / its counted frames",
          "[loss]") {
  // Non-keyposes of the example: b0 counts t1, t2 (losses 4, 3: mean 3.5, n = 2), b1 counts t1
  // (4, n = 1). Weights (1/2, 1/1) / (3/2) = (1/3, 2/3).
  auto e = example();
  const auto between = loss_frame_mask(e.valid, e.keymask, LossFrames::kNonKeyposes);
  CHECK(frame_l1(e.pred, e.gt, between, LossReduction::kInverseLength).item<double>() ==
        Approx(3.5 / 3.0 + 4.0 * 2.0 / 3.0));
  const auto w = frame_weights(between, LossReduction::kInverseLength);
  CHECK(w.sum().item<double>() == Approx(1.0));
  CHECK(w[0][1].item<double>() == Approx(1.0 / 6.0));  // (1/3) spread over b0's 2 frames
  CHECK(w[1][1].item<double>() == Approx(2.0 / 3.0));
  CHECK(w[0][0].item<double>() == 0.0);  // a keypose
  // Sequences of one length: the same as the plain per-sequence mean.
  const auto one = torch::tensor({{true, true, false}, {false, true, true}});
  CHECK(torch::allclose(frame_weights(one, LossReduction::kInverseLength),
                        frame_weights(one, LossReduction::kSequences)));
  // The units are the sequences' weights 1 / n_b, for the data-parallel mean.
  const auto units = loss_units(between, LossReduction::kInverseLength);
  CHECK(units.sizes() == torch::IntArrayRef({2, 1}));
  CHECK(units[0][0].item<double>() == Approx(0.5));
  CHECK(units[1][0].item<double>() == Approx(1.0));
  CHECK(frame_weights(torch::zeros({2, 3}, torch::kBool), LossReduction::kInverseLength).sum().item<double>() == 0);
  // The uncertainty loss takes the same weights.
  PoseLoss loss(PoseLossOptions(4).reduction(LossReduction::kInverseLength).frames(LossFrames::kNonKeyposes));
  auto pred = e.pred.clone().requires_grad_(true);
  auto l = loss->forward(pred, e.gt, e.valid, e.keymask);
  l.backward();
  CHECK(pred.grad()[1][1][0].abs().item<double>() == Approx(2.0 / 3.0 / 2.0));
  CHECK(pose_loss_options(4, "l1", "all", "inverse_length").reduction() == LossReduction::kInverseLength);
}

TEST_CASE("loss options come from their config names; an unknown name lists the choices", "[loss]") {
  const auto o = pose_loss_options(4, "l1", "non_keyposes", "sequences");
  CHECK(o.pose_dim() == 4);
  CHECK(o.weighting() == LossWeighting::kNone);
  CHECK(o.frames() == LossFrames::kNonKeyposes);
  CHECK(o.reduction() == LossReduction::kSequences);
  const auto d = pose_loss_options(4, "uncertainty", "all", "frames");
  CHECK(d.weighting() == LossWeighting::kUncertainty);
  CHECK(d.frames() == LossFrames::kAll);
  CHECK(d.reduction() == LossReduction::kFrames);
  CHECK_THROWS_WITH(pose_loss_options(4, "l2", "all", "frames"), Catch::Contains("'uncertainty' or 'l1'"));
  CHECK_THROWS_WITH(pose_loss_options(4, "l1", "some", "frames"), Catch::Contains("'all' or 'non_keyposes'"));
  CHECK_THROWS_WITH(pose_loss_options(4, "l1", "all", "sequence"),
                    Catch::Contains("loss reduction") && Catch::Contains("got 'sequence'"));
}
