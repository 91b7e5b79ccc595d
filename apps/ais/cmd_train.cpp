// ais train / ais run / ais config: training one run, running an experiment, showing a config.
#include <fmt/format.h>
#include <limits.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <csignal>
#include <filesystem>
#include <iostream>
#include <thread>

#include "aislib/core/error.h"
#include "aislib/core/files.h"
#include "aislib/core/logging.h"
#include "aislib/train/config.h"
#include "aislib/train/distributed.h"
#include "aislib/train/experiment.h"
#include "aislib/train/trainer.h"
#include "commands.h"
#include "self_path.h"

namespace fs = std::filesystem;

namespace ais {
namespace {

struct TrainArgs {
  std::string config;
  std::vector<std::string> overrides;
  std::string run_dir;
  bool resume = false;
  bool quiet = false;
  // Data-parallel training (train/distributed.h); -1 / empty: from the environment or defaults.
  int nproc = 1;
  int rank = -1;
  int world_size = -1;
  std::string master_addr;
  int master_port = -1;
};

std::vector<pid_t> g_children;
extern "C" void forward_signal(int sig) {
  for (pid_t p : g_children) ::kill(p, sig);
}

/// `ais train --nproc N`: N copies of this command as ranks 0..N-1 on 127.0.0.1, the cores split
/// between them; returns the first failing exit code (0 when all succeed).
int run_local_ranks(const TrainArgs& a, const std::vector<std::string>& argv_rest) {
  const int port = a.master_port > 0 ? a.master_port : aislib::train::free_local_port();
  const int hw = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  bool threads_given = false;
  for (const auto& o : a.overrides) threads_given |= o.rfind("train.threads=", 0) == 0;
  const std::string exe = self_path();
  struct sigaction sa {};
  sa.sa_handler = forward_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGTERM, &sa, nullptr);
  sigaction(SIGINT, &sa, nullptr);
  for (int r = 0; r < a.nproc; ++r) {
    std::vector<std::string> args = {exe, "train"};
    args.insert(args.end(), argv_rest.begin(), argv_rest.end());
    for (const std::string& x :
         {std::string("--rank"), std::to_string(r), std::string("--world-size"),
          std::to_string(a.nproc), std::string("--master-addr"), std::string("127.0.0.1"),
          std::string("--master-port"), std::to_string(port)}) {
      args.push_back(x);
    }
    if (!threads_given) {
      args.push_back("train.threads=" + std::to_string(std::max(1, hw / a.nproc)));
    }
    const pid_t pid = ::fork();
    if (pid < 0) {
      throw aislib::core::Error(aislib::core::ErrorClass::kGeneric,
                                "cannot fork rank " + std::to_string(r));
    }
    if (pid == 0) {
      std::vector<char*> cargv;
      cargv.reserve(args.size() + 1);
      for (auto& x : args) cargv.push_back(x.data());
      cargv.push_back(nullptr);
      ::execv(exe.c_str(), cargv.data());
      std::_Exit(127);
    }
    g_children.push_back(pid);
  }
  int rc = 0;
  for (size_t left = g_children.size(); left > 0; --left) {
    int status = 0;
    pid_t pid = -1;
    while ((pid = ::wait(&status)) < 0 && errno == EINTR) {
    }
    if (pid < 0) break;
    const int code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    if (code != 0 && rc == 0) {
      rc = code;
      // A failed rank leaves the others blocked in a collective: stop them.
      for (pid_t p : g_children) {
        if (p != pid) ::kill(p, SIGTERM);
      }
    }
  }
  g_children.clear();
  return rc;
}

int run_train(const TrainArgs& a) {
  namespace train = aislib::train;
  aislib::core::use_single_malloc_arena();  // before the data and OpenMP threads start
  train::DistributedOptions dopt = train::distributed_options_from_env();
  if (a.rank >= 0) dopt.rank = a.rank;
  if (a.world_size > 0) dopt.world_size = a.world_size;
  if (!a.master_addr.empty()) dopt.master_addr = a.master_addr;
  if (a.master_port > 0) dopt.master_port = a.master_port;
  train::init_process_group(dopt);
  const auto config = train::load_run_config(a.config, a.overrides);
  const std::string dir = a.run_dir.empty() ? (fs::path("runs") / config.name).string() : a.run_dir;
  auto data = train::load_training_data(config);
  aislib::core::log_info("{}: {} clips ({} train, {} val, {} test), D = {}", config.name,
                         data.clips.size(), data.train.size(), data.val.size(), data.test.size(),
                         data.schema.pose_dim());
  train::TrainerOptions to;
  to.run_dir = dir;
  to.resume = a.resume;
  to.quiet = a.quiet;
  const auto r = train::train(config, data, to);
  if (auto* g = train::current_process_group(); g != nullptr && !g->is_writer()) {
    train::destroy_process_group();
    return r.interrupted ? 130 : 0;
  }
  train::destroy_process_group();
  fmt::print(
      "{}: step {}, best validation {} {:.4f}, {:.1f} windows/s, data wait {:.1f}%\n  best: {}\n",
      dir, r.step, train::val_metric_label(config.train.val_metric), r.best_val_stl1,
      r.windows_per_second, 100.0 * r.data_wait_fraction,
      r.best_checkpoint);
  return r.interrupted ? 130 : 0;
}

struct RunArgs {
  std::string experiment;
  std::vector<std::string> overrides;
  int jobs = 1;
  std::string runs_dir = "runs";
  std::string results_dir = "results";
  bool quiet = false;
  bool collect = false;
  bool list = false;
  int task = -1;
};

void run_run(const RunArgs& a) {
  namespace train = aislib::train;
  const auto spec = train::read_experiment(a.experiment, a.overrides);
  aislib::core::log_info("experiment {} ({}): {} runs, {} baselines", spec.name, spec.scale,
                         spec.runs.size(), spec.baselines.size());
  train::ExperimentOptions o;
  o.runs_dir = a.runs_dir;
  o.results_dir = a.results_dir;
  o.jobs = a.jobs;
  o.ais_binary = self_path();
  o.quiet = a.quiet;
  o.collect = a.collect;
  o.task = a.task;
  o.command_line = command_line();
  if (a.list) {
    // One line per run: index (for --task / Slurm array ids), variant, seed, run directory.
    for (size_t i = 0; i < spec.runs.size(); ++i) {
      std::cout << fmt::format("{}\t{}\t{}\t{}\n", i, spec.runs[i].first,
                               spec.runs[i].second.train.seed,
                               train::experiment_run_dir(spec, o, i));
    }
    return;
  }
  const auto result = train::run_experiment(spec, o);
  if (a.task >= 0) {
    std::cout << spec.runs[a.task].second.name << ": trained and evaluated in "
              << train::experiment_run_dir(spec, o, a.task) << "\n";
    return;
  }
  std::cout << result.markdown << "\nwritten: " << train::experiment_results_base(spec, o) << ".md, .csv\n";
}

}  // namespace

void register_train(CLI::App& app) {
  auto targs = std::make_shared<TrainArgs>();
  auto* t = app.add_subcommand("train", "Train one model from a YAML run config");
  t->add_option("--config,-c", targs->config, "YAML run config")
      ->required()
      ->check(CLI::ExistingFile);
  t->add_option("overrides", targs->overrides, "Overrides key.sub=value (e.g. train.steps=100)");
  t->add_option("--run-dir", targs->run_dir, "Run directory (default: runs/<name>)");
  t->add_flag("--resume", targs->resume,
              "Continue from RUN_DIR/last (same data order and RNG state)");
  t->add_flag("--quiet,-q", targs->quiet, "No progress line (for CI logs)");
  t->add_option("--nproc", targs->nproc,
                "Data-parallel processes on this machine (Gloo on 127.0.0.1)")
      ->check(CLI::Range(1, 256));
  t->add_option("--rank", targs->rank, "This process's rank (default: $RANK, else 0)")
      ->check(CLI::NonNegativeNumber);
  t->add_option("--world-size", targs->world_size,
                "Number of processes (default: $WORLD_SIZE, else 1)")
      ->check(CLI::PositiveNumber);
  t->add_option("--master-addr", targs->master_addr,
                "Rank 0's host (default: $MASTER_ADDR, else 127.0.0.1)");
  t->add_option("--master-port", targs->master_port,
                "Rank 0's TCP port (default: $MASTER_PORT, else 29500)")
      ->check(CLI::Range(1, 65535));
  t->callback([targs] {
    if (targs->nproc > 1) {
      if (targs->rank >= 0 || targs->world_size > 0) {
        throw CLI::ValidationError(
            "--nproc", "starts its own ranks: do not combine it with --rank/--world-size");
      }
      // The same command for every rank, without --nproc (ranks are added by run_local_ranks).
      std::vector<std::string> rest = {"--config", targs->config};
      if (!targs->run_dir.empty()) rest.insert(rest.end(), {"--run-dir", targs->run_dir});
      if (targs->resume) rest.push_back("--resume");
      if (targs->quiet) rest.push_back("--quiet");
      rest.insert(rest.end(), targs->overrides.begin(), targs->overrides.end());
      const int rc = run_local_ranks(*targs, rest);
      if (rc != 0) throw CLI::RuntimeError(rc);
      return;
    }
    const int rc = run_train(*targs);
    if (rc != 0) throw CLI::RuntimeError(rc);
  });

  auto rargs = std::make_shared<RunArgs>();
  auto* r = app.add_subcommand(
      "run", "Run an experiment: train its variants and seeds, evaluate, write the table");
  r->add_option("experiment", rargs->experiment, "experiments/NAME.yaml")
      ->required()
      ->check(CLI::ExistingFile);
  r->add_option("overrides", rargs->overrides, "scale=quick|paper and key.sub=value overrides");
  r->add_option("--jobs,-j", rargs->jobs,
                "Independent runs trained in parallel processes (cores are split)")
      ->check(CLI::Range(1, 256));
  r->add_option("--runs-dir", rargs->runs_dir, "Where run directories go (default: runs)");
  r->add_option("--results-dir", rargs->results_dir,
                "Where NAME.md and NAME.csv go (default: results)");
  r->add_flag("--quiet,-q", rargs->quiet, "No progress lines");
  r->add_flag("--collect", rargs->collect,
              "Train nothing: gather the finished runs' scores (evaluating any not yet scored) "
              "into the table");
  r->add_option("--task", rargs->task,
                "Only run number I of --list (one Slurm array task); no table")
      ->check(CLI::NonNegativeNumber);
  r->add_flag("--list", rargs->list,
              "Print the runs (index, variant, seed, run directory) and exit");
  r->callback([rargs] { run_run(*rargs); });

  auto cargs = std::make_shared<TrainArgs>();
  auto* c = app.add_subcommand(
      "config", "Configs: `ais config show FILE [key=value ...]` prints the resolved config");
  auto* show = c->add_subcommand(
      "show", "Print the resolved config (defaults, includes and overrides applied)");
  show->add_option("config", cargs->config, "YAML run config")
      ->required()
      ->check(CLI::ExistingFile);
  show->add_option("overrides", cargs->overrides, "Overrides key.sub=value");
  c->require_subcommand(1);
  show->callback([cargs] {
    namespace train = aislib::train;
    // An experiment file shows its base config; its `experiment` block is read by `ais run`.
    const auto config = train::read_run_config(
        train::load_document(cargs->config, cargs->overrides), {"experiment"});
    std::cout << aislib::config::Document::from_string(train::to_json(config).dump()).dump()
              << "\n";
  });
}

}  // namespace ais
