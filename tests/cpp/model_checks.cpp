#include "model_checks.h"

#include <unistd.h>

#include <filesystem>

#include "aislib/models/builder.h"
#include "aislib/models/checkpoint.h"
#include "support.h"

namespace aislib::testing {
namespace {
bool finite(const torch::Tensor& t) { return torch::isfinite(t).all().item<bool>(); }
}  // namespace

config::ModelConfig tiny_model_config() {
  config::ModelConfig c;
  c.encoder.name = "bilstm";
  c.encoder.bilstm.hidden = 8;
  c.encoder.bilstm.layers = 1;
  c.head.name = "ais";
  c.head.mlp.depth = 2;
  c.head.mlp.width = 16;
  return c;
}

void check_model_contract(const config::ModelConfig& config, const rig::RigSchema& schema,
                          const rig::MaskedBatch& batch, const std::string& tag) {
  const int64_t b = batch.s0.size(0), n = batch.s0.size(1), d = schema.pose_dim();
  torch::manual_seed(3);
  auto model = models::build_model(config, schema);
  auto out = model->forward(batch);

  REQUIRE(out.p_pred.sizes() == torch::IntArrayRef({b, n, d}));
  CHECK(finite(out.p_pred));
  for (const auto* diag : {&out.alpha, &out.beta, &out.p_interp, &out.p_synth}) {
    if (diag->defined()) {
      CHECK(diag->sizes() == out.p_pred.sizes());
      CHECK(finite(*diag));
    }
  }

  // A random projection of the output, so that no gradient cancels by symmetry.
  auto weights = torch::randn(out.p_pred.sizes());
  (out.p_pred * weights).sum().backward();
  for (const auto& p : model->named_parameters()) {
    INFO("parameter " << p.key());
    REQUIRE(p.value().grad().defined());
    CHECK(p.value().grad().abs().max().item<float>() > 0);
  }

  torch::manual_seed(3);
  auto again = models::build_model(config, schema);
  CHECK(torch::equal(again->forward(batch).p_pred, out.p_pred));

  model->eval();
  const auto path = (std::filesystem::temp_directory_path() /
                     ("aislib_model_checks_" + std::to_string(::getpid()) + "_" + tag + ".ckpt"))
                        .string();
  models::save_checkpoint(path, *model, config, schema);
  auto ck = models::load_checkpoint(path);
  std::filesystem::remove(path);
  torch::NoGradGuard no_grad;
  CHECK(torch::equal(ck.model->forward(batch).p_pred, model->forward(batch).p_pred));
}

}  // namespace aislib::testing
