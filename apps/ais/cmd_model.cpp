// ais model: inspect model architectures (summary) and the registered components (list).
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "aislib/models/builder.h"
#include "aislib/models/checkpoint.h"
#include "aislib/models/registry.h"
#include "commands.h"

namespace ais {
namespace {

struct SummaryArgs {
  std::string config;
  std::string checkpoint;
  std::vector<std::string> overrides;
};

std::string describe_rig(const aislib::rig::RigSchema& schema) {
  int rotations = 0, others = 0;
  for (const auto& s : schema.slices()) {
    (s.kind == aislib::rig::AttributeKind::kRotation ? rotations : others) += 1;
  }
  return "D = " + std::to_string(schema.pose_dim()) + " (" + std::to_string(rotations) +
         " 6D rotation blocks, " + std::to_string(others) + " linear attributes, " +
         std::to_string(schema.discrete_dim()) + " discrete attributes held from keyposes)";
}

void run_summary(const SummaryArgs& args) {
  namespace models = aislib::models;
  if (!args.checkpoint.empty()) {
    auto ck = models::load_checkpoint(args.checkpoint);
    std::cout << "checkpoint: " << args.checkpoint << "\n"
              << describe_rig(ck.schema) << "\n"
              << models::summarize(*ck.model);
    return;
  }
  const auto config = models::load_model_config(args.config, args.overrides);
  const auto schema = models::schema_from_config(config.rig);
  auto model = models::build_model(config, schema);
  std::cout << "config: " << args.config << "\n"
            << describe_rig(schema) << "\n"
            << models::summarize(*model);
}

void run_list() {
  namespace models = aislib::models;
  std::cout << "encoders:\n";
  for (const auto& n : models::encoder_registry().names()) {
    std::cout << "  " << n << ": " << models::encoder_registry().description(n) << "\n";
  }
  std::cout << "heads:\n";
  for (const auto& n : models::head_registry().names()) {
    std::cout << "  " << n << ": " << models::head_registry().description(n) << "\n";
  }
}

}  // namespace

void register_model(CLI::App& app) {
  auto* cmd = app.add_subcommand("model", "Model architectures: summary, list");
  cmd->require_subcommand(1);

  auto args = std::make_shared<SummaryArgs>();
  auto* summary = cmd->add_subcommand(
      "summary", "Print the architecture and the parameter count of every submodule");
  auto* config = summary->add_option("--config", args->config,
                                     "YAML file with a model section (D from model.rig)");
  auto* checkpoint =
      summary->add_option("--checkpoint", args->checkpoint, "A checkpoint file instead");
  config->excludes(checkpoint);
  summary->add_option("--set", args->overrides,
                      "Override a config value, e.g. --set model.head.name=direct (repeatable)");
  summary->callback([args, config, checkpoint] {
    if (config->count() + checkpoint->count() == 0) {
      throw CLI::RequiredError("--config or --checkpoint");
    }
    run_summary(*args);
  });

  cmd->add_subcommand("list", "List the registered encoders and heads")->callback(run_list);
}

}  // namespace ais
