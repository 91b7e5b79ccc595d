// libFuzzer entry point; built once per target with AISLIB_FUZZ_TARGET="bvh" (curves, config,
// checkpoint). Run through scripts/fuzz.sh TARGET SECONDS.
#include <torch/torch.h>

#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "aislib/config/model_config.h"
#include "aislib/core/logging.h"
#include "aislib/models/builder.h"
#include "targets.h"

namespace {

/// Seed checkpoints are made, not copied: a few tiny models of different encoders and heads,
/// written into $AISLIB_FUZZ_WRITE_SEEDS by `fuzz_checkpoint` before the fuzzing run.
void write_checkpoint_seeds(const std::string& dir) {
  namespace models = aislib::models;
  std::filesystem::create_directories(dir);
  const char* kModels[] = {
      "model: {rig: {rotations: 1, translations: 1}, encoder: {name: bilstm, bilstm: {layers: 1, "
      "hidden: 4}}, head: {name: ais, mlp: {depth: 2, width: 4}}}",
      "model: {rig: {rotations: 1, scalars: 2}, encoder: {name: transformer, transformer: {layers: "
      "1, heads: 1, width: 4, feedforward: 8, positions: learned, max_length: 8}}, head: {name: "
      "direct, mlp: {depth: 1, width: 4}}}",
      "model: {rig: {rotations: 2}, encoder: {name: bilstm, bilstm: {layers: 1, hidden: 2, "
      "input_projection: 3}}, head: {name: interp_offset, mlp: {depth: 1, width: 2}}}",
  };
  int i = 0;
  for (const char* text : kModels) {
    auto doc = aislib::config::Document::from_string(text, "seed.yaml");
    aislib::config::Diagnostics diag;
    const auto config = models::read_model_config(doc.root(diag).section("model"));
    diag.throw_if_any("seed.yaml");
    const auto schema = models::schema_from_config(config.rig);
    torch::manual_seed(i);
    auto model = models::build_model(config, schema);
    const auto poses = torch::randn({5, schema.pose_dim()});
    const auto norm = aislib::rig::Normalizer::fit({poses}, schema);
    models::save_checkpoint(dir + "/seed" + std::to_string(i) + ".ckpt", *model, config, schema,
                            i == 1 ? nullptr : &norm, {{"step", i}});
    ++i;
  }
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  aislib::core::set_log_level(aislib::core::LogLevel::kOff);  // warnings per input are noise
  torch::set_num_threads(1);
  if (const char* dir = std::getenv("AISLIB_FUZZ_WRITE_SEEDS")) {
    write_checkpoint_seeds(dir);
    std::exit(0);
  }
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  aislib::fuzz::run_one(AISLIB_FUZZ_TARGET,
                        std::string_view(reinterpret_cast<const char*>(data), size));
  return 0;
}
