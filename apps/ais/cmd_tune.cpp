// ais tune: a hyperparameter search over an experiment's `tune:` block (docs/tuning.md). The block
// is validated here (a bad one exits 4 before anything starts); the search itself is the Python
// module aislib.tune on Optuna, which this command replaces itself with, so that the CLI and
// `python3 -m aislib.tune` are one implementation.
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <memory>

#include "aislib/core/error.h"
#include "aislib/core/logging.h"
#include "aislib/train/tune.h"
#include "commands.h"
#include "self_path.h"

namespace fs = std::filesystem;

namespace ais {
namespace {

struct TuneArgs {
  std::string experiment;
  std::vector<std::string> overrides;
  int trials = 0;
  int jobs = 1;
  std::string storage;
  std::string runs_dir = "runs";
  std::string results_dir = "results";
  std::vector<std::string> variants;
  bool quiet = false;
};

/// The build's (or install's) python folder holding the aislib package: $AISLIB_PYTHONPATH, else
/// ../python beside this executable (build/apps/ais -> build/python).
std::string python_path() {
  if (const char* p = std::getenv("AISLIB_PYTHONPATH"); p != nullptr && *p != 0) return p;
  return (fs::path(self_path()).parent_path().parent_path() / "python").string();
}

[[noreturn]] void hand_over(const TuneArgs& a) {
  const char* py_env = std::getenv("AISLIB_PYTHON");
  const std::string python = py_env != nullptr && *py_env != 0 ? py_env : "/usr/bin/python3";
  std::vector<std::string> args = {python, "-m", "aislib.tune", a.experiment};
  args.insert(args.end(), a.overrides.begin(), a.overrides.end());
  args.insert(args.end(),
              {"--jobs", std::to_string(a.jobs), "--runs-dir", a.runs_dir, "--results-dir",
               a.results_dir, "--ais", self_path(), "--command", command_line()});
  if (a.trials > 0) args.insert(args.end(), {"--trials", std::to_string(a.trials)});
  if (!a.storage.empty()) args.insert(args.end(), {"--storage", a.storage});
  for (const auto& v : a.variants) args.insert(args.end(), {"--variant", v});
  if (a.quiet) args.push_back("--quiet");
  const char* old = std::getenv("PYTHONPATH");
  const std::string path =
      python_path() + (old != nullptr && *old != 0 ? ":" + std::string(old) : "");
  ::setenv("PYTHONPATH", path.c_str(), 1);
  std::vector<char*> argv;
  for (auto& x : args) argv.push_back(x.data());
  argv.push_back(nullptr);
  ::execv(python.c_str(), argv.data());
  throw aislib::core::Error(aislib::core::ErrorClass::kGeneric,
                            "cannot start '" + python + "' for the search (set AISLIB_PYTHON)");
}

}  // namespace

void register_tune(CLI::App& app) {
  auto a = std::make_shared<TuneArgs>();
  auto* t = app.add_subcommand(
      "tune", "Hyperparameter search over an experiment's tune: block (Optuna; docs/tuning.md)");
  t->add_option("experiment", a->experiment, "experiments/NAME.yaml with a tune: block")
      ->required()
      ->check(CLI::ExistingFile);
  t->add_option("overrides", a->overrides,
                "scale=NAME, key.sub=value, tune.key=value overrides and override files");
  t->add_option("--trials,-n", a->trials, "Trials per study in all (default: tune.trials)")
      ->check(CLI::PositiveNumber);
  t->add_option("--jobs,-j", a->jobs, "Trials trained in parallel by this process")
      ->check(CLI::Range(1, 256));
  t->add_option("--storage", a->storage,
                "Optuna storage URL shared by the workers (default: "
                "sqlite:///RUNS/NAME/SCALE/tune/study.db)");
  t->add_option("--runs-dir", a->runs_dir, "Where run directories go (default: runs)");
  t->add_option("--results-dir", a->results_dir,
                "Where NAME-SCALE-tune.md goes (default: results)");
  t->add_option("--variant", a->variants,
                "Only tune this variant (repeatable; default: every tuned one)");
  t->add_flag("--quiet,-q", a->quiet, "No progress lines");
  t->callback([a] {
    // Every problem of the block at once, exit 4, before Python starts.
    const auto spec = aislib::train::read_tune(a->experiment, a->overrides);
    aislib::core::log_info("tune {} ({}): {} studies", spec.experiment.name, spec.experiment.scale,
                           spec.studies.size());
    std::cout.flush();
    hand_over(*a);
  });
}

}  // namespace ais
