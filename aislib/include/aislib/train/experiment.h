#pragma once
// Experiments: a base config + a scale + named variants + seeds, expanded into runs, trained
// (finished runs skipped, interrupted ones resumed), evaluated on the Algo, Rand and Prod sets and
// summarised in a paper-style table (results/NAME-SCALE.md and .csv, with their provenance).
//
//   experiment:
//     name: table_a_heads
//     seeds: [0, 1]
//     scale: quick                      # chosen with `scale=paper` on the command line
//     scales: {quick: [train.steps=800], paper: [data.window=224, ...]}
//     variants: {ais: [model.head.name=ais], direct: [model.head.name=direct]}
//     baselines: [slerp, spline]        # classical baselines evaluated on the same sets
//     variant_sets:                     # other variants, chosen with `variants=tuned`
//       tuned: ["../results/tune_x-{scale}-tune/best.yaml"]  # their experiment.variants
//   data: ... model: ... schedule: ... train: ... eval: ...
//   tune: ...                           # the search space of `ais tune` (train/tune.h)
//
// An override that names a .yaml file (no '=') is an override file: a mapping `key.path: value`,
// each entry applied as `key.path=value` (e.g. the best.yaml that `ais tune` writes).

#include <array>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "aislib/core/provenance.h"
#include "aislib/eval/baselines.h"
#include "aislib/eval/evaluator.h"
#include "aislib/train/claims.h"
#include "aislib/train/config.h"
#include "aislib/train/pipeline.h"

namespace aislib::train {

struct Variant {
  std::string name;
  std::vector<std::string> overrides;
};

struct ExperimentSpec {
  std::string name;
  std::string source;  ///< the YAML file
  std::string scale;
  std::vector<uint64_t> seeds = {0};
  std::vector<Variant> variants;
  std::vector<std::string> baselines;
  std::vector<Claim> claims;  ///< experiment.claims (claims.h)
  /// The resolved config of every (variant, seed), in order.
  std::vector<std::pair<std::string, RunConfig>> runs;  ///< (variant name, config)
  std::vector<std::string>
      scale_overrides;  ///< the chosen scale's run overrides (experiment.* removed)
  /// The command line's run overrides alone (override files expanded; no experiment.*, tune.*).
  std::vector<std::string> command_overrides;
  /// The chosen experiment.variant_sets entry ("" = experiment.variants); the runs' experiment
  /// name is then NAME-SET, so that they never share run directories with the default set's.
  std::string variant_set;
};

/// The entries of an override file (a YAML mapping `key.path: value`), each as "key.path=value".
std::vector<std::string> read_override_file(const std::string& path);
/// `overrides` with each override file (an argument without '=' that ends in .yaml or .yml)
/// replaced by its entries, in place.
std::vector<std::string> expand_override_files(const std::vector<std::string>& overrides);

/// Reads an experiment file; `overrides` are "a.b=value", "scale=NAME", "variants=SET" and
/// override files. Every variant's config is validated here, so a mistake fails before any
/// training starts.
ExperimentSpec read_experiment(const std::string& path,
                               const std::vector<std::string>& overrides = {});

/// One evaluation set: the whole test clips (root-relative, normalised) with their keyposes.
struct EvalSetData {
  std::string name;  ///< algo | rand | prod
  std::vector<eval::EvalSequence> sequences;
};

/// Algo (DBA), Rand (random r, fixed seed) and Prod (production keys) sets of the test clips,
/// through schedules::make_eval_set. A set the data cannot give (no production keys) is left out
/// with a warning.
std::vector<EvalSetData> build_eval_sets(const RunConfig& config, const PreparedData& data);

using SetScore = eval::EvalScores;

/// STL1, NPSS and plain L1 of a predictor over an evaluation set (normalised pose space).
SetScore evaluate(const eval::Predictor& predictor, const rig::RigSchema& schema,
                  const EvalSetData& set, int64_t batch_size = 32);

/// A trained checkpoint as a predictor (eval mode, no grad).
eval::Predictor checkpoint_predictor(const std::string& path);

struct ExperimentOptions {
  std::string runs_dir = "runs";
  std::string results_dir = "results";
  int jobs = 1;
  /// The `ais` executable that trains runs in parallel processes when jobs > 1 (the CLI passes
  /// itself); empty: runs train one after another in this process.
  std::string ais_binary;
  bool quiet = false;
  std::function<void(const std::string& run, const nlohmann::json&)> on_log;
  /// Gather only (`ais run --collect`): nothing is trained; finished runs are evaluated if they
  /// have no eval.json yet, unfinished ones are left out of the table with a warning.
  bool collect = false;
  /// Only run `task` (an index into spec.runs, e.g. $SLURM_ARRAY_TASK_ID): train and evaluate it,
  /// write no table (`ais run --task I`). -1: every run.
  int task = -1;
  /// The command that started the experiment, recorded beside the results (provenance).
  std::string command_line;
};

/// Where a table comes from; written at the top of results/NAME-SCALE.md and .csv, and (per
/// run trained by this invocation) into the run's provenance.json.
using ExperimentProvenance = core::Provenance;

/// Where one run of a table was trained: its revision and training time, from the run
/// directory's provenance.json (or meta.json), and whether this command trained it.
struct RunOrigin {
  std::string revision;       ///< "<sha>[-dirty]", "unknown" when the run directory has none
  double train_seconds = -1;  ///< training wall time, -1 when not recorded
  bool reused = false;        ///< finished before this command started
};

/// The results file's "runs:" line: how many runs were trained by this command and how many
/// reused, and each revision they were trained at with its run count and training time, e.g.
/// "6 runs: 2 trained by this command, 4 reused; trained at 1a2b3c4 (4 runs, 3 min 10 s of
/// training), 5d6e7f8 (2 runs, 1 min 02 s)". A reused table's wall time is not its cost; this is.
std::string describe_run_origins(const std::vector<RunOrigin>& runs);

/// The run directory of run i of an experiment (runs_dir/NAME/SCALE/VARIANT/seedS).
std::string experiment_run_dir(const ExperimentSpec& spec, const ExperimentOptions& options,
                               size_t i);

struct ExperimentResult {
  /// row -> set -> scores over seeds
  std::map<std::string, std::map<std::string, std::vector<SetScore>>> scores;
  /// row -> set -> the column of each entry of `scores`: the NAME of a ROW@NAME variant (e.g. a
  /// leave-one-out fold), "" for a plain variant; a baseline's is its data group. A row scored on
  /// several columns of one set is summarised over its columns' means (mean ± std over folds).
  std::map<std::string, std::map<std::string, std::vector<std::string>>> columns;
  std::vector<std::string> rows;  ///< variants then baselines, in order
  std::vector<std::string> sets;
  /// LaFAN1 protocol (eval.sets contains lafan1): row -> gap -> (l2p, l2q, npss) over seeds.
  std::map<std::string, std::map<int64_t, std::vector<std::array<double, 3>>>> lafan1;
  int64_t lafan1_windows = 0;
  ExperimentProvenance provenance;
  std::vector<ClaimResult> claims;
  std::string markdown;
  std::string csv;
};

/// results/NAME-SCALE (without extension): the table's files for a spec.
std::string experiment_results_base(const ExperimentSpec& spec, const ExperimentOptions& options);

ExperimentResult run_experiment(const ExperimentSpec& spec, const ExperimentOptions& options);

/// The paper-style table (mean ± std over seeds, best per column in bold).
std::string format_markdown(const ExperimentResult& result, const std::string& title);
std::string format_csv(const ExperimentResult& result);

}  // namespace aislib::train
