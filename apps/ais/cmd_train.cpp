// ais train / ais run / ais config: training one run, running an experiment, showing a config.
#include <unistd.h>

#include <fmt/format.h>

#include <csignal>
#include <filesystem>
#include <iostream>
#include <limits.h>
#include <thread>

#include "aislib/core/error.h"
#include "aislib/core/logging.h"
#include "aislib/train/config.h"
#include "aislib/train/experiment.h"
#include "aislib/train/trainer.h"
#include "commands.h"

namespace fs = std::filesystem;

namespace ais {
namespace {

std::string self_path() {
  char buf[PATH_MAX];
  const ssize_t n = ::readlink("/proc/self/exe", buf, sizeof(buf) - 1);
  if (n <= 0) return "";
  buf[n] = 0;
  return buf;
}

struct TrainArgs {
  std::string config;
  std::vector<std::string> overrides;
  std::string run_dir;
  bool resume = false;
  bool quiet = false;
};

int run_train(const TrainArgs& a) {
  namespace train = aislib::train;
  const auto config = train::load_run_config(a.config, a.overrides);
  const std::string dir = a.run_dir.empty() ? (fs::path("runs") / config.name).string() : a.run_dir;
  auto data = train::load_training_data(config);
  aislib::core::log_info("{}: {} clips ({} train, {} val, {} test), D = {}", config.name, data.clips.size(),
                         data.train.size(), data.val.size(), data.test.size(), data.schema.pose_dim());
  train::TrainerOptions to;
  to.run_dir = dir;
  to.resume = a.resume;
  to.quiet = a.quiet;
  const auto r = train::train(config, data, to);
  fmt::print("{}: step {}, best validation STL1 {:.4f}, {:.1f} windows/s, data wait {:.1f}%\n  best: {}\n", dir,
             r.step, r.best_val_stl1, r.windows_per_second, 100.0 * r.data_wait_fraction, r.best_checkpoint);
  return r.interrupted ? 130 : 0;
}

struct RunArgs {
  std::string experiment;
  std::vector<std::string> overrides;
  int jobs = 1;
  std::string runs_dir = "runs";
  std::string results_dir = "results";
  bool quiet = false;
};

void run_run(const RunArgs& a) {
  namespace train = aislib::train;
  const auto spec = train::read_experiment(a.experiment, a.overrides);
  aislib::core::log_info("experiment {} ({}): {} runs, {} baselines", spec.name, spec.scale, spec.runs.size(),
                         spec.baselines.size());
  train::ExperimentOptions o;
  o.runs_dir = a.runs_dir;
  o.results_dir = a.results_dir;
  o.jobs = a.jobs;
  o.ais_binary = self_path();
  o.quiet = a.quiet;
  const auto result = train::run_experiment(spec, o);
  std::cout << result.markdown << "\nwritten: " << (fs::path(a.results_dir) / (spec.name + ".md")).string()
            << ", .csv\n";
}

}  // namespace

void register_train(CLI::App& app) {
  auto targs = std::make_shared<TrainArgs>();
  auto* t = app.add_subcommand("train", "Train one model from a YAML run config");
  t->add_option("--config,-c", targs->config, "YAML run config")->required()->check(CLI::ExistingFile);
  t->add_option("overrides", targs->overrides, "Overrides key.sub=value (e.g. train.steps=100)");
  t->add_option("--run-dir", targs->run_dir, "Run directory (default: runs/<name>)");
  t->add_flag("--resume", targs->resume, "Continue from RUN_DIR/last (same data order and RNG state)");
  t->add_flag("--quiet,-q", targs->quiet, "No progress line (for CI logs)");
  t->callback([targs] {
    const int rc = run_train(*targs);
    if (rc != 0) throw CLI::RuntimeError(rc);
  });

  auto rargs = std::make_shared<RunArgs>();
  auto* r = app.add_subcommand("run", "Run an experiment: train its variants and seeds, evaluate, write the table");
  r->add_option("experiment", rargs->experiment, "experiments/NAME.yaml")->required()->check(CLI::ExistingFile);
  r->add_option("overrides", rargs->overrides, "scale=quick|paper and key.sub=value overrides");
  r->add_option("--jobs,-j", rargs->jobs, "Independent runs trained in parallel processes (cores are split)")
      ->check(CLI::Range(1, 256));
  r->add_option("--runs-dir", rargs->runs_dir, "Where run directories go (default: runs)");
  r->add_option("--results-dir", rargs->results_dir, "Where NAME.md and NAME.csv go (default: results)");
  r->add_flag("--quiet,-q", rargs->quiet, "No progress lines");
  r->callback([rargs] { run_run(*rargs); });

  auto cargs = std::make_shared<TrainArgs>();
  auto* c = app.add_subcommand("config", "Configs: `ais config show FILE [key=value ...]` prints the resolved config");
  auto* show = c->add_subcommand("show", "Print the resolved config (defaults, includes and overrides applied)");
  show->add_option("config", cargs->config, "YAML run config")->required()->check(CLI::ExistingFile);
  show->add_option("overrides", cargs->overrides, "Overrides key.sub=value");
  c->require_subcommand(1);
  show->callback([cargs] {
    namespace train = aislib::train;
    // An experiment file shows its base config; its `experiment` block is read by `ais run`.
    const auto config = train::read_run_config(train::load_document(cargs->config, cargs->overrides), {"experiment"});
    std::cout << aislib::config::Document::from_string(train::to_json(config).dump()).dump() << "\n";
  });
}

}  // namespace ais
