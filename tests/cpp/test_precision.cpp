// GEMM precision (models/precision.h): names, the fallback where bf16 is not native, bf16
// rounding against hand-computed patterns and torch's own conversion, bf16 GEMMs against products
// of bf16-rounded operands, and the AIS-BiLSTM's forward and backward in bf16 against fp32.
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <thread>

#include "aislib/config/reader.h"
#include "aislib/core/error.h"
#include "aislib/models/builder.h"
#include "aislib/models/precision.h"
#include "aislib/models/threaded_gemm.h"
#include "aislib/rig/masking.h"
#include "aislib/train/config.h"
#include "models/bf16_panels.h"
#include "support.h"
#include "support_files.h"

using namespace aislib;
using models::Precision;

namespace {

/// Sets an environment variable for the lifetime of the object, then restores it.
class EnvSet {
 public:
  EnvSet(const char* name, const char* value) : name_(name) {
    if (const char* old = std::getenv(name)) previous_ = old;
    ::setenv(name, value, 1);
  }
  ~EnvSet() {
    if (previous_) {
      ::setenv(name_.c_str(), previous_->c_str(), 1);
    } else {
      ::unsetenv(name_.c_str());
    }
  }
  EnvSet(const EnvSet&) = delete;
  EnvSet& operator=(const EnvSet&) = delete;

 private:
  std::string name_;
  std::optional<std::string> previous_;
};

uint16_t bf16_bits(float x) {
  uint16_t out = 0;
  models::round_to_bf16(&x, &out, 1);
  return out;
}

float from_bits(uint32_t bits) {
  float x = 0;
  std::memcpy(&x, &bits, sizeof x);
  return x;
}

/// ||a - b|| / ||b||.
double relative_error(const torch::Tensor& a, const torch::Tensor& b) {
  return (a - b).norm().item<double>() / b.norm().item<double>();
}

/// Products of the bf16-rounded operands in float64: what a bf16 GEMM with exact accumulation
/// gives (torch's own float -> bf16 conversion, not ours).
torch::Tensor bf16_reference(const torch::Tensor& a, const torch::Tensor& b) {
  auto round = [](const torch::Tensor& x) { return x.to(torch::kBFloat16).to(torch::kDouble); };
  return torch::mm(round(a), round(b));
}

}  // namespace

TEST_CASE("precision names parse; an unknown one lists the known names", "[precision]") {
  CHECK(models::parse_precision("fp32") == Precision::kFp32);
  CHECK(models::parse_precision("bf16") == Precision::kBf16);
  CHECK(models::precision_name(Precision::kBf16) == "bf16");
  CHECK_THROWS_WITH(models::parse_precision("fp16"),
                    Catch::Contains("unknown precision 'fp16'") && Catch::Contains("fp32, bf16"));
  auto doc = config::Document::from_string("train: {precision: fp16}\n", "p.yaml");
  try {
    train::read_run_config(doc);
    FAIL("train.precision: fp16 was accepted");
  } catch (const config::ConfigError& e) {
    CHECK_THAT(e.what(), Catch::Contains("train.precision") && Catch::Contains("bf16"));
  }
  auto ok = train::read_run_config(config::Document::from_string("train: {precision: bf16}\n"));
  CHECK(ok.train.precision == "bf16");
  CHECK(train::to_json(ok)["train"]["precision"] == "bf16");
}

TEST_CASE("bf16 requested without native support runs in fp32 and says why", "[precision]") {
  const EnvSet disable("AISLIB_DISABLE_BF16", "1");
  CHECK_FALSE(models::bf16_supported());
  std::string warning;
  CHECK(models::resolve_precision(Precision::kBf16, &warning) == Precision::kFp32);
  CHECK_THAT(warning, Catch::Contains("bf16 was requested") &&
                          Catch::Contains("AISLIB_DISABLE_BF16") &&
                          Catch::Contains("running in fp32"));
  CHECK(models::resolve_precision(Precision::kFp32, &warning) == Precision::kFp32);
  CHECK(warning.empty());
  {
    const EnvSet enable("AISLIB_DISABLE_BF16", "0");  // "0" does not disable
    CHECK(models::resolve_precision(Precision::kBf16, &warning) ==
          (models::bf16_supported() ? Precision::kBf16 : Precision::kFp32));
  }
}

TEST_CASE("the precision guard is per thread, nests and restores", "[precision]") {
  CHECK(models::gemm_precision() == Precision::kFp32);
  {
    const models::PrecisionGuard outer(Precision::kBf16);
    CHECK(models::gemm_precision() == Precision::kBf16);
    {
      const models::PrecisionGuard inner(Precision::kFp32);
      CHECK(models::gemm_precision() == Precision::kFp32);
    }
    CHECK(models::gemm_precision() == Precision::kBf16);
    Precision other = Precision::kBf16;
    std::thread([&] { other = models::gemm_precision(); }).join();
    CHECK(other == Precision::kFp32);
  }
  CHECK(models::gemm_precision() == Precision::kFp32);
}

TEST_CASE("fp32 -> bf16 rounds to nearest, ties to even, and keeps NaN and infinities",
          "[precision]") {
  // bf16 keeps the top 16 bits of a float: 1 + 2^-7 is its next value after 1.
  CHECK(bf16_bits(1.0f) == 0x3f80);
  CHECK(bf16_bits(from_bits(0x3f808000)) == 0x3f80);  // 1 + 2^-8: halfway, to even (0x3f80)
  CHECK(bf16_bits(from_bits(0x3f818000)) == 0x3f82);  // 1 + 3·2^-8: halfway, to even (0x3f82)
  CHECK(bf16_bits(from_bits(0x3f808001)) == 0x3f81);  // just above halfway: up
  CHECK(bf16_bits(from_bits(0x3f807fff)) == 0x3f80);  // just below: down
  CHECK(bf16_bits(-0.0f) == 0x8000);
  CHECK(bf16_bits(std::numeric_limits<float>::infinity()) == 0x7f80);
  CHECK(bf16_bits(from_bits(0x7f7fffff)) == 0x7f80);      // the largest float rounds to infinity
  const uint16_t nan = bf16_bits(from_bits(0x7f800001));  // a NaN with only low mantissa bits
  CHECK((nan & 0x7f80) == 0x7f80);
  CHECK((nan & 0x007f) != 0);  // still a NaN, not infinity
  // Against torch's own conversion (c10::BFloat16) on random values of many magnitudes.
  torch::manual_seed(3);
  auto x = torch::randn({4096}) * torch::exp(torch::randn({4096}) * 10);
  std::vector<uint16_t> ours(4096);
  models::round_to_bf16(x.data_ptr<float>(), ours.data(), 4096);
  const auto theirs = x.to(torch::kBFloat16).contiguous();
  CHECK(std::memcmp(ours.data(), theirs.data_ptr<at::BFloat16>(), 4096 * sizeof(uint16_t)) == 0);
}

TEST_CASE(
    "fp32 -> bf16 of long arrays (32 at a time where the CPU converts natively) has the bits of "
    "one value at a time in every position, subnormals included",
    "[precision]") {
  // Block 0 (elements 0-31): ties, NaN, infinities, -0 and the largest float; block 1 (32-63):
  // the same and a subnormal, which the native conversion would flush to zero; block 2: random;
  // then a tail of 5 that no block covers.
  const std::vector<uint32_t> specials = {0x3f808000, 0x3f818000, 0x3f808001, 0x3f807fff,
                                          0x80000000, 0x7f800000, 0xff800000, 0x7f7fffff,
                                          0x7f800001, 0xffc00000};
  torch::manual_seed(4);
  const int64_t n = 3 * 32 + 5;
  auto x = torch::randn({n}) * 3;
  auto* xs = x.data_ptr<float>();
  for (size_t i = 0; i < specials.size(); ++i) {
    xs[3 * i] = from_bits(specials[i]);
    xs[32 + 3 * i + 1] = from_bits(specials[i]);
  }
  xs[32 + 30] = from_bits(0x00012345);   // a subnormal: 1.04e-40
  xs[32 + 31] = -from_bits(0x00010001);  // -9.2e-41: bf16 0x8001 (the native instruction: -0)
  xs[n - 1] = from_bits(0x3f818000);
  std::vector<uint16_t> ours(n);
  models::round_to_bf16(xs, ours.data(), n);
  for (int64_t i = 0; i < n; ++i) {
    INFO("element " << i << " = " << xs[i]);
    CHECK(ours[i] == bf16_bits(xs[i]));
  }
  CHECK(ours[62] != 0);  // the subnormal kept its value
  CHECK(ours[63] == 0x8001);
  // The non-NaN ones against torch's own conversion too.
  const auto theirs = x.to(torch::kBFloat16).contiguous();
  const auto* t = reinterpret_cast<const uint16_t*>(theirs.data_ptr<at::BFloat16>());
  for (int64_t i = 0; i < n; ++i) {
    if (std::isnan(xs[i])) continue;
    INFO("element " << i << " = " << xs[i]);
    CHECK(ours[i] == t[i]);
  }
}

TEST_CASE("bf16 GEMMs multiply bf16-rounded operands with fp32 accumulation", "[precision]") {
  if (!models::bf16_supported()) {
    WARN("this CPU has no avx512_bf16: the bf16 GEMM checks do not apply");
    return;
  }
  const int threads = GENERATE(1, 2);
  INFO("threads " << threads);
  const ThreadsRestored restore_threads;
  torch::set_num_threads(threads);
  torch::manual_seed(5);
  auto a = torch::randn({203, 300}), b = torch::randn({300, 100}), bias = torch::randn({100});
  const auto want = bf16_reference(a, b);
  const models::PrecisionGuard bf16(Precision::kBf16);
  auto check = [&](const torch::Tensor& got, const torch::Tensor& reference) {
    // fp32 accumulation over K = 300: far below bf16's rounding of the operands (2^-9).
    CHECK(relative_error(got.to(torch::kDouble), reference) < 1e-6);
    // ... and not an fp32 product: the operands' rounding shows.
    CHECK(relative_error(got, torch::mm(a, b)) > 1e-4);
  };
  check(models::threaded_mm(a, b), want);
  check(models::threaded_mm(a.t().contiguous().t(), b), want);  // a transposed view of a
  check(models::threaded_mm(a, b.t().contiguous().t()), want);  // and of b
  CHECK(relative_error(models::threaded_mm(a, b, bias).to(torch::kDouble),
                       want + bias.to(torch::kDouble)) < 1e-6);  // the bias added in fp32
  // Into a slice of a larger buffer (the Bi-LSTM's gate buffer).
  auto big = torch::full({203, 150}, 7.0f);
  auto slice = big.narrow(1, 20, 100);
  models::threaded_mm_out(slice, a, b);
  CHECK(relative_error(slice.to(torch::kDouble), want) < 1e-6);
  CHECK(big.narrow(1, 0, 20).eq(7.0f).all().item<bool>());
  CHECK(big.narrow(1, 120, 30).eq(7.0f).all().item<bool>());
  // The raw entry point on the calling thread: C += A B^T (the recurrent step's product).
  constexpr int64_t kA = int64_t{203} * 300, kB = int64_t{100} * 300;
  std::vector<uint16_t> ab(kA), bt(kB);
  models::round_to_bf16(a.data_ptr<float>(), ab.data(), kA);
  const auto b_t = b.t().contiguous();
  models::round_to_bf16(b_t.data_ptr<float>(), bt.data(), kB);
  auto c = torch::ones({203, 100});
  models::gemm_bf16(false, true, 203, 100, 300, 1.0f, ab.data(), 300, bt.data(), 300, 1.0f,
                    c.data_ptr<float>(), 100);
  CHECK(relative_error(c.to(torch::kDouble), want + 1.0) < 1e-6);
}

TEST_CASE(
    "the AIS-BiLSTM in bf16 matches fp32 within bf16 tolerance, forward and backward; "
    "each sequence's result is the same alone or in a batch; the backward keeps the "
    "forward's precision",
    "[precision]") {
  if (!models::bf16_supported()) {
    WARN("this CPU has no avx512_bf16: the bf16 model checks do not apply");
    return;
  }
  const int threads = GENERATE(1, 2);
  // Both multiples of 8 (fp32 takes its panel kernels); 96 is wider than a panel block.
  const int64_t hidden = GENERATE(16, 96);
  const ThreadsRestored restore_threads;
  torch::set_num_threads(threads);
  config::ModelConfig config;
  config.encoder.name = "bilstm";
  config.encoder.bilstm.hidden = hidden;
  config.encoder.bilstm.layers = 2;
  config.head.name = "ais";
  config.head.mlp.depth = 2;
  config.head.mlp.width = 32;
  config.rig.rotations = 2;
  config.rig.translations = 2;
  const auto schema = models::schema_from_config(config.rig);
  INFO("threads " << threads << ", hidden " << hidden);
  torch::manual_seed(11);
  const int64_t batch = 5, n = 24, d = schema.pose_dim();
  auto poses = torch::rand({batch, n, d}) * 2 - 1;
  auto keymask = torch::rand({batch, n}) < 0.25;
  keymask.select(1, 0).fill_(true);
  keymask.select(1, n - 1).fill_(true);
  auto lengths = torch::full({batch}, n, torch::kLong);
  lengths[3] = n - 7;  // one padded sequence
  const auto weight = torch::randn({batch, n, d});
  torch::manual_seed(2);
  auto model = models::build_model(config, schema);
  model->train();
  // The prediction and every parameter gradient of the first `rows` sequences, the loss
  // weighting only those in `loss_rows`; backward_inside: backward under the same guard, else
  // after it has gone.
  auto run = [&](Precision p, int64_t rows, int64_t loss_rows, bool backward_inside) {
    model->zero_grad();
    const auto masked = rig::make_masked_batch(poses.narrow(0, 0, rows), keymask.narrow(0, 0, rows),
                                               lengths.narrow(0, 0, rows));
    auto w = weight.narrow(0, 0, rows).clone();
    w.narrow(0, loss_rows, rows - loss_rows).zero_();
    torch::Tensor y;
    {
      const models::PrecisionGuard guard(p);
      y = model->forward(masked).p_pred;
      if (backward_inside) (y * w).sum().backward();
    }
    if (!backward_inside) (y * w).sum().backward();
    std::vector<torch::Tensor> out = {y.detach().narrow(0, 0, loss_rows).clone()};
    for (const auto& param : model->parameters()) {
      if (param.grad().defined()) out.push_back(param.grad().clone());
    }
    return out;
  };
  const auto fp32 = run(Precision::kFp32, batch, batch, true);
  const auto bf16 = run(Precision::kBf16, batch, batch, true);
  const auto bf16_after = run(Precision::kBf16, batch, batch, false);
  REQUIRE(fp32.size() == bf16.size());
  REQUIRE(fp32.size() > 10);
  // bf16 keeps 8 significant bits (a relative rounding of 2^-9 per operand). The prediction
  // moves by about that; gradients, sums over frames with cancellations, by more: the whole
  // gradient within 3 %, each tensor within 15 % (a wrong transpose or layout gives 100 %).
  CHECK(relative_error(bf16[0], fp32[0]) < 0.01);
  CHECK(relative_error(bf16[0], fp32[0]) > 1e-5);  // ... and it is bf16, not fp32 renamed
  std::vector<torch::Tensor> all_fp32, all_bf16;
  for (size_t i = 1; i < fp32.size(); ++i) {
    INFO("parameter gradient " << i);
    CHECK(relative_error(bf16[i], fp32[i]) < 0.15);
    all_fp32.push_back(fp32[i].flatten());
    all_bf16.push_back(bf16[i].flatten());
  }
  CHECK(relative_error(torch::cat(all_bf16), torch::cat(all_fp32)) < 0.03);
  for (size_t i = 0; i < bf16.size(); ++i) {
    INFO("tensor " << i);
    CHECK(torch::equal(bf16_after[i], bf16[i]));  // the backward ran in bf16 too
  }
  // The first sequence alone (batch 1: fp32 would take its matrix-vector path) and in the batch
  // with the others out of the loss: the same bf16 products row by row, fp32 sums in another
  // order at most.
  const auto alone = run(Precision::kBf16, 1, 1, true);
  const auto in_batch = run(Precision::kBf16, batch, 1, true);
  for (size_t i = 0; i < alone.size(); ++i) {
    INFO("tensor " << i << " (0: the prediction, then parameter gradients)");
    CHECK(relative_error(alone[i], in_batch[i]) < 1e-5);
  }
}

TEST_CASE(
    "the bf16 panel kernel multiplies bf16-rounded operands with fp32 accumulation, at every "
    "batch remainder and panel width, accumulating or not",
    "[precision]") {
  if (!models::bf16_panels_available()) {
    WARN("no bf16 panel kernels here (no avx512_bf16, or a non-GCC or ASan build)");
    return;
  }
  const int64_t depth = GENERATE(16, 64, 256), cols = GENERATE(16, 48, 256);
  const int64_t batch = GENERATE(1, 13, 16);
  const bool accumulate = GENERATE(false, true);
  INFO("depth " << depth << ", cols " << cols << ", batch " << batch << ", accumulate "
                << accumulate);
  torch::manual_seed(static_cast<uint64_t>(depth * 1000 + cols + batch));
  auto x = torch::randn({batch, depth}), m = torch::randn({depth, cols});
  const auto c0 = torch::randn({batch, cols});
  // M packed from its transpose's storage (the forward product's layout: M = W_hh^T).
  const auto w = m.t().contiguous();
  const auto panels = models::pack_bf16_panels(w.data_ptr<float>(), depth, cols, 1, depth);
  std::vector<uint16_t> xb(static_cast<size_t>(batch * depth));
  models::round_to_bf16(x.data_ptr<float>(), xb.data(), batch * depth);
  auto out = c0.clone();
  models::panel_gemm_bf16(panels.data(), xb.data(), out.data_ptr<float>(), batch, depth, cols,
                          accumulate);
  auto want = bf16_reference(x, m);
  if (accumulate) want += c0.to(torch::kDouble);
  CHECK(relative_error(out.to(torch::kDouble), want) < 1e-6);
  CHECK(relative_error(out, torch::mm(x, m) + (accumulate ? c0 : torch::zeros_like(c0))) > 1e-4);
}

TEST_CASE(
    "the Bi-LSTM's bf16 recurrent panel kernels give oneDNN's bf16 products, forward and "
    "backward, at every batch remainder and panel width",
    "[precision]") {
  if (!models::bf16_panels_available()) {
    WARN("no bf16 panel kernels here (no avx512_bf16, or a non-GCC or ASan build)");
    return;
  }
  // H = 16: one 16-wide panel backward; 48: a pair and a single; 64: pairs only. Batch 13 takes
  // the 8-, 4- and 1-row blocks.
  const int64_t hidden = GENERATE(16, 48, 64);
  INFO("hidden " << hidden);
  const ThreadsRestored restore_threads;
  torch::set_num_threads(1);
  config::ModelConfig config;
  config.encoder.name = "bilstm";
  config.encoder.bilstm.hidden = hidden;
  config.encoder.bilstm.layers = 2;
  config.head.name = "ais";
  config.rig.rotations = 2;
  config.rig.translations = 1;
  const auto schema = models::schema_from_config(config.rig);
  torch::manual_seed(7);
  const int64_t batch = 13, n = 20;
  auto keymask = torch::rand({batch, n}) < 0.3;
  keymask.select(1, 0).fill_(true);
  keymask.select(1, n - 1).fill_(true);
  const auto masked = rig::make_masked_batch(torch::rand({batch, n, schema.pose_dim()}) * 2 - 1,
                                             keymask, torch::full({batch}, n, torch::kLong));
  const auto weight = torch::randn({batch, n, schema.pose_dim()});
  auto model = models::build_model(config, schema);
  model->train();
  auto run = [&] {
    model->zero_grad();
    const models::PrecisionGuard guard(Precision::kBf16);
    auto y = model->forward(masked).p_pred;
    (y * weight).sum().backward();
    std::vector<torch::Tensor> out = {y.detach()};
    for (const auto& param : model->parameters()) {
      if (param.grad().defined()) out.push_back(param.grad().clone());
    }
    return out;
  };
  const auto panels = run();
  std::vector<torch::Tensor> onednn;
  {
    const EnvSet off("AISLIB_BF16_PANELS", "0");
    CHECK_FALSE(models::bf16_panels_available());
    onednn = run();
  }
  REQUIRE(panels.size() == onednn.size());
  bool any_bits_differ = false;
  for (size_t i = 0; i < panels.size(); ++i) {
    INFO("tensor " << i << " (0: the prediction, then parameter gradients)");
    // The same bf16 products (each kernel within 1e-7 of exact, above), fp32 sums in another
    // order. That last-bit difference in h or a gate grad flips the bf16 rounding of a few
    // operands of the next step (a 2^-8 jump each), so the two drift apart by up to 3e-4 here
    // (H = 64), still far below bf16 against fp32 (1e-2) or a wrong layout (1).
    CHECK(relative_error(panels[i], onednn[i]) < 2e-3);
    any_bits_differ = any_bits_differ || !torch::equal(panels[i], onednn[i]);
  }
  CHECK(any_bits_differ);  // the switch did change the kernels
}

TEST_CASE(
    "ais eval --precision: bf16 without native support scores in fp32, warns and says so; "
    "an unknown precision is a usage error",
    "[precision][cli]") {
  const auto dir = testing::temp_dir("precision", "eval");
  const std::string json = dir + "/eval.json";
  const std::vector<std::string> args = {"eval",
                                         "--model",
                                         "baseline:slerp",
                                         "--set",
                                         "prod",
                                         "--data",
                                         testing::data_dir() + "/quaternius/Male_Casual",
                                         "--json",
                                         json};
  {
    const EnvSet disable("AISLIB_DISABLE_BF16", "1");
    testing::StderrCapture err;
    auto with = args;
    with.insert(with.end(), {"--precision", "bf16"});
    REQUIRE(testing::run_ais(with) == 0);
    CHECK_THAT(err.text(), Catch::Contains("bf16 was requested, but AISLIB_DISABLE_BF16 is set: "
                                           "running in fp32"));
    const auto report = nlohmann::json::parse(core::read_text_file(json));
    CHECK(report["precision"] == "fp32");
  }
  testing::StderrCapture err;
  auto bad = args;
  bad.insert(bad.end(), {"--precision", "fp16"});
  // Refused by CLI11's option check, with its exit code (docs/security.md) and the choices.
  CHECK(testing::run_ais(bad) == 105);
  CHECK_THAT(err.text(), Catch::Contains("--precision") && Catch::Contains("fp16"));
}
