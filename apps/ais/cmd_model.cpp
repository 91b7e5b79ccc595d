// ais model: inspect model architectures (summary), the registered components and the model zoo
// (list), and add trained models to a zoo (register, scores).
#include <fmt/format.h>

#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "aislib/core/error.h"
#include "aislib/models/builder.h"
#include "aislib/models/checkpoint.h"
#include "aislib/models/registry.h"
#include "aislib/zoo/zoo.h"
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
    auto ck = models::load_checkpoint(aislib::zoo::resolve(args.checkpoint));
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

std::string megabytes(int64_t bytes) { return fmt::format("{:.2f} MB", bytes / 1e6); }

void run_zoo_list() {
  namespace zoo = aislib::zoo;
  const auto entries = zoo::list();
  std::cout << "zoo folders: " << zoo::user_dir() << " (user), " << zoo::shipped_dir()
            << " (shipped)\n";
  if (entries.empty()) std::cout << "no zoo models\n";
  for (const auto& e : entries) {
    std::cout << e.name << ": " << e.description << "\n"
              << "  rig: " << e.rig.controllers << " controllers, D = " << e.rig.pose_dim
              << ", schema " << e.rig.schema_hash << "; " << megabytes(e.bytes) << ", sha256 "
              << e.sha256.substr(0, 12) << "..., in " << e.folder << "\n"
              << "  data: " << e.data << " (licence: " << e.licence << ")\n";
    if (!e.scores.empty()) {
      std::string line;
      for (const auto& [k, v] : e.scores)
        line += fmt::format("{}{} {:.4g}", line.empty() ? "" : ", ", k, v);
      std::cout << "  held out: " << e.held_out << ": " << line << "\n";
    }
  }
}

void run_list(bool zoo) {
  if (zoo) {
    run_zoo_list();
    return;
  }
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

  auto zoo = std::make_shared<bool>(false);
  auto* list = cmd->add_subcommand("list", "List the registered encoders and heads, or the zoo");
  list->add_flag("--zoo", *zoo, "List the model zoo's models (shipped and user)");
  list->callback([zoo] { run_list(*zoo); });

  auto reg = std::make_shared<aislib::zoo::RegisterOptions>();
  auto checkpoint_path = std::make_shared<std::string>();
  auto* r = cmd->add_subcommand("register",
                                "Add a trained checkpoint to a zoo folder (default: the user zoo)");
  r->add_option("checkpoint", *checkpoint_path, "best.ckpt of a run")->required();
  r->add_option("--name", reg->name, "the zoo name ([A-Za-z0-9_.-]+)")->required();
  r->add_option("--folder", reg->folder,
                "zoo folder (default: $AISLIB_MODELS or ~/.local/share/aislib/models)");
  r->add_option("--description", reg->description, "one line for `ais model list --zoo`");
  r->add_option("--data", reg->data, "what it was trained on");
  r->add_option("--licence", reg->licence, "the training data's licence")->required();
  r->add_option("--held-out", reg->held_out, "what its scores are measured on");
  r->add_option("--trained-command", reg->trained_command, "the command that trained it");
  r->add_option("--prepare-command", reg->prepare_command,
                "the command that makes the held-out data, when it is generated");
  r->add_flag("--replace", reg->replace, "replace a model of the same name");
  r->callback([reg, checkpoint_path] {
    const auto e = aislib::zoo::register_model(*checkpoint_path, *reg);
    std::cout << "registered zoo:" << e.name << " in " << e.folder << " (" << megabytes(e.bytes)
              << ", sha256 " << e.sha256 << ")\n";
  });

  auto scores_folder = std::make_shared<std::string>();
  auto scores_name = std::make_shared<std::string>();
  auto scores_json = std::make_shared<std::string>();
  auto* sc = cmd->add_subcommand(
      "scores", "Record a zoo model's held-out scores from `ais eval --model zoo:NAME --json F`");
  sc->add_option("name", *scores_name, "the zoo name")->required();
  sc->add_option("--json", *scores_json, "the report of ais eval --json")->required();
  sc->add_option("--folder", *scores_folder, "zoo folder (default: the user zoo)");
  sc->callback([scores_folder, scores_name, scores_json] {
    const auto folder = scores_folder->empty() ? aislib::zoo::user_dir() : *scores_folder;
    const auto e =
        aislib::zoo::set_scores(folder, *scores_name, aislib::core::read_text_file(*scores_json));
    std::cout << "zoo:" << e.name << ": " << e.scores.size() << " scores from `" << e.score_command
              << "`\n";
  });
}

}  // namespace ais
