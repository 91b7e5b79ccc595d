#include "aislib/train/experiment.h"

#include <fmt/format.h>
#include <spawn.h>
#include <sys/wait.h>
#include <torch/torch.h>
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <set>
#include <thread>

#include "aislib/config/paths.h"
#include "aislib/core/error.h"
#include "aislib/core/files.h"
#include "aislib/core/logging.h"
#include "aislib/core/provenance.h"
#include "aislib/eval/lafan1.h"
#include "aislib/eval/metrics.h"
#include "aislib/infer/plot.h"
#include "aislib/models/checkpoint.h"
#include "aislib/models/precision.h"
#include "aislib/schedules/eval_sets.h"
#include "aislib/schedules/registry.h"
#include "aislib/train/trainer.h"

extern char** environ;
namespace fs = std::filesystem;

namespace aislib::train {
namespace {

// Variant "name@tag" (the same model on other data, e.g. "citl@lafan1") is reported in row "name".
std::string row_of(const std::string& variant) { return variant.substr(0, variant.find('@')); }
/// "a, b, c" for an error message's list of known names; "none" when there are none.
std::string known_names(const std::vector<std::string>& names) {
  std::string known;
  for (const auto& n : names) known += (known.empty() ? "" : ", ") + n;
  return known.empty() ? "none" : known;
}
std::string column_of(const std::string& variant) {
  const auto at = variant.find('@');
  return at == std::string::npos ? std::string() : variant.substr(at + 1);
}

/// "key: stored -> wanted" for every leaf where two resolved configs differ (dotted paths).
void config_differences(const nlohmann::json& stored, const nlohmann::json& wanted,
                        const std::string& prefix, std::vector<std::string>& out) {
  if (stored.is_object() && wanted.is_object()) {
    std::set<std::string> keys;
    for (const auto& [k, v] : stored.items()) keys.insert(k);
    for (const auto& [k, v] : wanted.items()) keys.insert(k);
    for (const auto& k : keys) {
      const auto a = stored.contains(k) ? stored.at(k) : nlohmann::json();
      const auto b = wanted.contains(k) ? wanted.at(k) : nlohmann::json();
      config_differences(a, b, prefix.empty() ? k : prefix + "." + k, out);
    }
  } else if (stored != wanted) {
    out.push_back(prefix + ": " + stored.dump() + " -> " + wanted.dump());
  }
}

/// Why the run directory cannot be reused for `cfg` ("" if it can): a run that exists was trained
/// with another config. Its config.json is read back through the config reader, so keys added
/// since (at their defaults) do not count; train.threads is the runner's own (--jobs).
std::string reuse_problem(const std::string& dir, const RunConfig& cfg) {
  const std::string path = dir + "/config.json";
  if (!fs::exists(path)) return "";
  nlohmann::json stored;
  try {
    auto doc = config::Document::from_string(core::read_text_file(path), path);
    auto again = read_run_config(doc, {"experiment", "tune"});
    again.train.threads = cfg.train.threads;
    stored = to_json(again);
  } catch (const std::exception& e) {
    return std::string("its config.json no longer reads: ") + e.what();
  }
  std::vector<std::string> diffs;
  config_differences(stored, to_json(cfg), "", diffs);
  if (diffs.empty()) return "";
  std::string out = "it was trained with another config (";
  for (size_t i = 0; i < diffs.size() && i < 5; ++i) out += (i ? "; " : "") + diffs[i];
  if (diffs.size() > 5) out += fmt::format("; and {} more", diffs.size() - 5);
  return out + ")";
}

std::string run_dir_of(const ExperimentOptions& o, const ExperimentSpec& spec,
                       const std::string& variant, uint64_t seed) {
  return (fs::path(o.runs_dir) / spec.name / spec.scale / variant / ("seed" + std::to_string(seed)))
      .string();
}

/// Waits for one of `running` to end; returns its exit code (128 + signal) and, in `ended`, its
/// pid.
int spawn_and_wait_any(std::vector<pid_t>& running, pid_t* ended = nullptr) {
  int status = 0;
  const pid_t pid = ::wait(&status);
  running.erase(std::remove(running.begin(), running.end(), pid), running.end());
  if (ended != nullptr) *ended = pid;
  if (WIFEXITED(status)) return WEXITSTATUS(status);
  return 128 + (WIFSIGNALED(status) ? WTERMSIG(status) : 0);
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

/// provenance.json of a run trained by this invocation: the experiment's command, revision and
/// machine, and this run's training wall time.
void write_run_provenance(const std::string& dir, const ExperimentProvenance& p,
                          double train_seconds) {
  const nlohmann::json j = {{"command", p.command},
                            {"git_revision", p.revision},
                            {"experiment_started", p.started},
                            {"machine", p.machine_start},
                            {"finished", core::utc_now()},
                            {"train_wall_seconds", train_seconds}};
  core::write_file_atomic(dir + "/provenance.json", j.dump(2) + "\n");
}

/// A run directory's RunOrigin: provenance.json (written by the runner when the run finished),
/// then meta.json (written by the trainer) for what the first lacks.
RunOrigin read_run_origin(const std::string& dir, bool reused) {
  RunOrigin o;
  o.reused = reused;
  for (const char* file : {"/provenance.json", "/meta.json"}) {
    if (!fs::exists(dir + file)) continue;
    try {
      const auto j = nlohmann::json::parse(core::read_text_file(dir + file));
      if (o.revision.empty() && j.contains("git_revision"))
        o.revision = j.at("git_revision").get<std::string>();
      if (o.train_seconds < 0 && j.contains("train_wall_seconds"))
        o.train_seconds = j.at("train_wall_seconds").get<double>();
    } catch (const nlohmann::json::exception&) {
      // Provenance only: a damaged file leaves the field unknown.
    }
  }
  if (o.revision.empty()) o.revision = "unknown";
  return o;
}

/// "1a2b3c4" or "1a2b3c4-dirty" from a full revision.
std::string short_revision(const std::string& revision) {
  const auto hex = revision.find_first_not_of("0123456789abcdef");
  const size_t sha = hex == std::string::npos ? revision.size() : hex;
  if (sha < 7) return revision;
  return revision.substr(0, 7) + revision.substr(sha);
}

}  // namespace

std::string describe_run_origins(const std::vector<RunOrigin>& runs) {
  if (runs.empty()) return "";
  const auto reused = static_cast<size_t>(
      std::count_if(runs.begin(), runs.end(), [](const RunOrigin& o) { return o.reused; }));
  const size_t n = runs.size();
  std::string out = fmt::format("{} run{}", n, n == 1 ? "" : "s");
  if (reused == 0) {
    out += n == 1 ? ", trained by this command" : ", all trained by this command";
  } else if (reused == n) {
    out += n == 1 ? ", reused from an earlier command" : ", all reused from earlier commands";
  } else {
    out += fmt::format(": {} trained by this command, {} reused", n - reused, reused);
  }
  // Revisions in order of first appearance, with their run counts and training time.
  struct Revision {
    std::string name;
    size_t runs = 0;
    double seconds = 0;
    bool untimed = false;  // some run has no recorded training time
  };
  std::vector<Revision> revisions;
  for (const auto& o : runs) {
    auto it = std::find_if(revisions.begin(), revisions.end(),
                           [&](const Revision& r) { return r.name == o.revision; });
    if (it == revisions.end()) it = revisions.insert(revisions.end(), Revision{o.revision});
    ++it->runs;
    if (o.train_seconds < 0) it->untimed = true;
    else it->seconds += o.train_seconds;
  }
  out += "; trained at ";
  for (size_t i = 0; i < revisions.size(); ++i) {
    const auto& r = revisions[i];
    out += (i > 0 ? ", " : "") + short_revision(r.name) +
           fmt::format(" ({} run{}, ", r.runs, r.runs == 1 ? "" : "s") +
           (r.untimed ? "training time not recorded for some"
                      : core::format_duration(r.seconds) + " of training") +
           ")";
  }
  return out;
}

std::vector<std::string> read_override_file(const std::string& path) {
  YAML::Node node;
  try {
    node = YAML::Load(core::read_text_file(path));
  } catch (const YAML::Exception& e) {
    throw core::ParseError(path, e.mark.line >= 0 ? e.mark.line + 1 : 0, e.msg);
  }
  if (node.IsNull()) return {};
  if (!node.IsMap())
    throw core::ParseError(path, 1, "an override file is a mapping of key.path: value");
  std::vector<std::string> out;
  for (const auto& kv : node) {
    YAML::Emitter value;  // flow style: one line, as on a command line
    value << YAML::Flow << kv.second;
    out.push_back(kv.first.Scalar() + "=" + value.c_str());
  }
  return out;
}

std::vector<std::string> expand_override_files(const std::vector<std::string>& overrides) {
  std::vector<std::string> out;
  for (const auto& o : overrides) {
    const auto ext = fs::path(o).extension();
    if (o.find('=') != std::string::npos || (ext != ".yaml" && ext != ".yml")) {
      out.push_back(o);
      continue;
    }
    if (!fs::is_regular_file(o)) throw core::IoError("override file '" + o + "' does not exist");
    for (auto& entry : read_override_file(o)) out.push_back(std::move(entry));
  }
  return out;
}

namespace {
/// An override's value read as YAML, as every override's is, when it must be a list of strings
/// ("[0,1,2]" for seeds, "[a=1, b=2]" for a variant); errors name `context`.
std::vector<std::string> override_list(const std::string& value, const std::string& context) {
  auto one = config::Document::from_string("value: " + value, context);
  config::Diagnostics diag;
  auto list = one.root(diag).strings("value", {});
  diag.throw_if_any(context);
  return list;
}

/// The variants of a variant set: the `experiment.variants` mapping of each of its files (the
/// best.yaml files of `ais tune`), which must have been written at the experiment's scale.
/// "{scale}" in a file name is the scale; relative names are against the experiment's folder.
std::vector<Variant> variant_set_variants(config::Section& sets, const std::string& set,
                                          const std::vector<std::string>& files,
                                          const std::string& experiment_path,
                                          const std::string& scale) {
  std::vector<Variant> out;
  for (std::string file : files) {
    for (size_t at; (at = file.find("{scale}")) != std::string::npos;) file.replace(at, 7, scale);
    if (fs::path(file).is_relative())
      file = (fs::path(experiment_path).parent_path() / file).lexically_normal().string();
    if (!fs::is_regular_file(file)) {
      sets.report(set, "'" + file + "' does not exist (`ais tune` writes it: docs/tuning.md)");
      continue;
    }
    config::Diagnostics diag;
    const auto doc = config::Document::from_file(file);
    auto root = doc.root(diag);
    const std::string written_at = root.string("experiment.scale", scale);
    if (written_at != scale) {
      sets.report(set, "'" + file + "' was written at scale " + written_at + ", not " + scale);
    }
    auto variants = root.section("experiment.variants");
    for (const auto& name : variants.keys()) {
      if (std::any_of(out.begin(), out.end(), [&](const Variant& v) { return v.name == name; })) {
        sets.report(set, "variant '" + name + "' is in two files ('" + file + "' is the second)");
      }
      out.push_back({name, variants.strings(name, {})});
    }
    for (const auto& issue : diag.issues())
      sets.report(set, file + ": " + issue.path + ": " + issue.message);
  }
  return out;
}
}  // namespace

ExperimentSpec read_experiment(const std::string& path,
                               const std::vector<std::string>& overrides_in) {
  ExperimentSpec spec;
  spec.source = path;
  const auto overrides = expand_override_files(overrides_in);
  // "experiment.*" overrides edit the experiment block itself ("scale=NAME" is short for
  // experiment.scale=NAME, "variants=SET" for experiment.variant_set=SET); "tune.*" ones belong to
  // `ais tune` (train/tune.h); everything else overrides every run's config. A variant name may
  // hold dots (random_0.8), so experiment.variants.NAME=[...] is applied after the block is read.
  std::vector<std::string> run_overrides, experiment_overrides;
  std::vector<std::pair<std::string, std::string>> variant_overrides;
  const std::string variants_prefix = "experiment.variants.";
  for (const auto& o : overrides) {
    const auto eq = o.find('=');
    if (o.rfind("scale=", 0) == 0) {
      experiment_overrides.push_back("experiment." + o);
    } else if (o.rfind("variants=", 0) == 0) {
      experiment_overrides.push_back("experiment.variant_set=" + o.substr(eq + 1));
    } else if (o.rfind("tune.", 0) == 0) {
      continue;
    } else if (o.rfind(variants_prefix, 0) == 0 && eq != std::string::npos &&
               eq > variants_prefix.size()) {
      variant_overrides.emplace_back(o.substr(variants_prefix.size(), eq - variants_prefix.size()),
                                     o.substr(eq + 1));
    } else if (o.rfind("experiment.", 0) == 0) {
      experiment_overrides.push_back(o);
    } else {
      run_overrides.push_back(o);
    }
  }
  auto doc = load_document(path, experiment_overrides);
  config::Diagnostics diag;
  auto root = doc.root(diag);
  auto ex = root.section("experiment");
  // name, scale and variant names become folders under --runs-dir and --results-dir.
  spec.name = config::path_component(ex, "name", fs::path(path).stem().string());
  const auto parse_seeds = [&spec](const std::vector<std::string>& seeds, config::Section& where,
                                   const std::string& key, const std::string& what) {
    spec.seeds.clear();
    for (const auto& s : seeds) {
      try {
        spec.seeds.push_back(std::stoull(s));
      } catch (const std::exception&) {
        where.report(key, what + "expected non-negative integers, got '" + s + "'");
      }
    }
  };
  parse_seeds(ex.strings("seeds", {"0"}), ex, "seeds", "");
  auto scales = ex.section("scales");
  std::vector<std::string> scale_names = scales.keys();
  spec.scale = ex.string("scale", scale_names.empty() ? "default" : scale_names.front());
  if (const auto problem = config::path_component_problem(spec.scale); !problem.empty()) {
    ex.report("scale", problem);
  }
  std::vector<std::string> scale_overrides;
  for (const auto& name : scale_names) {
    auto list = scales.strings(name, {});
    if (name == spec.scale) scale_overrides = list;
  }
  // A scale may set its own seeds ("experiment.seeds=[0,1,2]" in its list: medium runs three, quick
  // stays one); a seeds override on the command line still wins. No other experiment key belongs
  // there.
  const bool seeds_from_command_line =
      std::any_of(experiment_overrides.begin(), experiment_overrides.end(),
                  [](const std::string& o) { return o.rfind("experiment.seeds=", 0) == 0; });
  for (auto it = scale_overrides.begin(); it != scale_overrides.end();) {
    if (it->rfind("experiment.", 0) != 0) {
      ++it;
      continue;
    }
    const std::string seeds_prefix = "experiment.seeds=";
    if (it->rfind(seeds_prefix, 0) != 0) {
      scales.report(spec.scale,
                    "'" + *it + "': a scale may set experiment.seeds and no other experiment key");
    } else if (!seeds_from_command_line) {
      const auto list = override_list(it->substr(seeds_prefix.size()),
                                      "scale '" + spec.scale + "' experiment.seeds");
      parse_seeds(list, scales, spec.scale, "experiment.seeds: ");
    }
    it = scale_overrides.erase(it);
  }
  if (!scale_names.empty() &&
      std::find(scale_names.begin(), scale_names.end(), spec.scale) == scale_names.end()) {
    ex.report("scale",
              "unknown scale '" + spec.scale + "' (known: " + known_names(scale_names) + ")");
  }
  scales.finish();
  auto variants = ex.section("variants");
  for (const auto& name : variants.keys())
    spec.variants.push_back({name, variants.strings(name, {})});
  spec.variant_set = ex.string("variant_set", "");
  auto sets = ex.section("variant_sets");
  const auto set_names = sets.keys();
  for (const auto& name : set_names) {
    const auto files = sets.strings(name, {});
    if (const auto problem = config::path_component_problem(name); !problem.empty()) {
      sets.report(name, "variant set name " + problem);
    } else if (name == spec.variant_set) {
      spec.variants = variant_set_variants(sets, name, files, path, spec.scale);
    }
  }
  sets.finish();
  if (!spec.variant_set.empty() &&
      std::find(set_names.begin(), set_names.end(), spec.variant_set) == set_names.end()) {
    std::string message = "unknown variant set '" + spec.variant_set + "'";
    if (const auto m = config::closest_match(spec.variant_set, set_names); !m.empty())
      message += "; did you mean '" + m + "'?";
    ex.report("variant_set", message + " (known: " + known_names(set_names) + ")");
  }
  if (!spec.variant_set.empty()) spec.name += "-" + spec.variant_set;
  for (const auto& [name, value] : variant_overrides) {
    const auto list = override_list(value, "override 'experiment.variants." + name + "'");
    auto it = std::find_if(spec.variants.begin(), spec.variants.end(),
                           [&](const Variant& v) { return v.name == name; });
    if (it == spec.variants.end()) {
      spec.variants.push_back({name, list});
    } else {
      it->overrides = list;
    }
  }
  for (auto& v : spec.variants) {
    if (const auto problem = config::path_component_problem(v.name); !problem.empty()) {
      variants.report(v.name, "variant name " + problem);
    }
    // "SCALE:key=value" applies at that scale only: a variant may need a setting at one scale
    // without changing the others' (a key never holds ':', so a colon before '=' is a scale).
    std::vector<std::string> kept;
    for (const auto& o : v.overrides) {
      const auto colon = o.find(':');
      if (colon == std::string::npos || colon > o.find('=')) {
        kept.push_back(o);
        continue;
      }
      const auto scale = o.substr(0, colon);
      if (std::find(scale_names.begin(), scale_names.end(), scale) == scale_names.end()) {
        variants.report(v.name, "'" + o + "': unknown scale '" + scale +
                                    "' (known: " + known_names(scale_names) + ")");
      } else if (scale == spec.scale) {
        kept.push_back(o.substr(colon + 1));
      }
    }
    v.overrides = std::move(kept);
  }
  variants.finish();
  if (spec.variants.empty()) spec.variants.push_back({"default", {}});
  spec.baselines = ex.strings("baselines", {});
  const auto known_baselines = eval::baseline_names();
  for (const auto& b : spec.baselines) {
    if (std::find(known_baselines.begin(), known_baselines.end(), b) == known_baselines.end()) {
      ex.report("baselines",
                "unknown baseline '" + b + "' (known: " + known_names(known_baselines) + ")");
    }
  }
  spec.claims = read_claims(ex.section("claims"));
  {
    // Every row a claim names must be a variant's row or a baseline.
    std::set<std::string> rows(spec.baselines.begin(), spec.baselines.end());
    for (const auto& v : spec.variants) rows.insert(row_of(v.name));
    auto claims = ex.section("claims");
    for (const auto& c : spec.claims) {
      for (const auto* list : {&c.better, &c.than}) {
        for (const auto& r : *list) {
          if (!rows.count(r))
            claims.report(c.name, "unknown row '" + r + "' (rows: variants and baselines)");
        }
      }
    }
  }
  ex.finish();
  diag.throw_if_any(path);

  spec.scale_overrides = scale_overrides;
  spec.command_overrides = run_overrides;
  // Every run's config is read (and validated) now; all problems are reported together.
  std::vector<config::Issue> issues;
  for (const auto& v : spec.variants) {
    for (uint64_t seed : spec.seeds) {
      // Scale, then variant, then the command line: a key that the command line and a variant
      // both set takes the command line's value (docs/experiments.md, order of precedence).
      auto run_doc = load_document(path, spec.scale_overrides);
      try {
        for (const auto& o : v.overrides) run_doc.set(o);
        for (const auto& o : run_overrides) run_doc.set(o);
        run_doc.set("train.seed=" + std::to_string(seed));
        run_doc.set("name=" + spec.name + "/" + v.name + "/seed" + std::to_string(seed));
        spec.runs.emplace_back(v.name, read_run_config(run_doc, {"experiment", "tune"}));
      } catch (const config::ConfigError& e) {
        for (auto i : e.issues()) {
          i.message = "variant '" + v.name + "': " + i.message;
          if (std::none_of(issues.begin(), issues.end(), [&](const config::Issue& x) {
                return x.path == i.path && x.message == i.message;
              })) {
            issues.push_back(i);
          }
        }
      }
    }
  }
  if (!issues.empty()) throw config::ConfigError(path, issues);
  return spec;
}

std::vector<EvalSetData> build_eval_sets(const RunConfig& config, const PreparedData& data) {
  std::vector<EvalSetData> out;
  for (const auto& name : config.eval.sets) {
    if (name == "lafan1") continue;  // scored by the LaFAN1 protocol, see run_experiment
    const auto kind = schedules::parse_eval_set_kind(name);
    if (kind == schedules::EvalSetKind::kProd &&
        std::any_of(data.test.begin(), data.test.end(),
                    [&](int c) { return data.clips[c].production_keys.empty(); })) {
      core::log_warn("some test clips have no production keys: the prod set is left out");
      continue;
    }
    schedules::EvalSetOptions options;
    options.dba = config.schedule.dba;
    options.ratio = config.eval.rand_ratio;
    options.seed = config.eval.seed;
    const auto set =
        schedules::make_eval_set(kind, data.clips, data.test, &data.normalizer, options);
    EvalSetData d;
    d.name = name;
    for (size_t i = 0; i < set.clips.size(); ++i) {
      const auto& clip = data.clips[set.clips[i]];
      d.sequences.push_back(
          {clip.name, window_pose(data, set.clips[i], 0, clip.num_frames()), set.keys[i]});
    }
    out.push_back(std::move(d));
  }
  return out;
}

SetScore evaluate(const eval::Predictor& predictor, const rig::RigSchema& schema,
                  const EvalSetData& set, int64_t batch_size) {
  eval::EvalOptions options;
  options.batch_size = batch_size;
  return eval::evaluate_sequences(set.sequences, predictor, schema, options);
}

eval::Predictor checkpoint_predictor(const std::string& path) {
  auto ck = std::make_shared<models::Checkpoint>(models::load_checkpoint(path));
  ck->model->eval();
  return [ck, path](const rig::MaskedBatch& batch, const rig::RigSchema&) {
    models::require_pose_dim(*ck, path, batch.s0.size(-1) - 1);
    torch::NoGradGuard no_grad;
    return ck->model->forward(batch).p_pred;
  };
}

std::string experiment_run_dir(const ExperimentSpec& spec, const ExperimentOptions& options,
                               size_t i) {
  const auto& [variant, cfg] = spec.runs.at(i);
  return run_dir_of(options, spec, variant, cfg.train.seed);
}

ExperimentResult run_experiment(const ExperimentSpec& spec_in, const ExperimentOptions& options) {
  // --task I: one run only (a Slurm array task), no baselines and no table.
  if (options.task >= static_cast<int>(spec_in.runs.size())) {
    throw core::Error(core::ErrorClass::kUsage,
                      fmt::format("task {} is out of range: the experiment has {} runs (0-{})",
                                  options.task, spec_in.runs.size(), spec_in.runs.size() - 1));
  }
  ExperimentSpec task_spec;
  if (options.task >= 0) {
    task_spec = spec_in;
    task_spec.runs = {spec_in.runs[options.task]};
    task_spec.baselines.clear();
  }
  const ExperimentSpec& spec = options.task >= 0 ? task_spec : spec_in;
  ExperimentResult result;
  const auto started = std::chrono::steady_clock::now();
  result.provenance =
      core::start_provenance(options.command_line.empty() ? "ais run" : options.command_line);
  const int hw = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  const int jobs = std::max(1, options.jobs);

  // 1. Train what is not done yet.
  std::vector<std::pair<std::string, std::string>> todo;  // (run dir, name)
  // A run directory trained with another config is never reused in silence (nor resumed).
  std::vector<std::string> stale;
  for (const auto& [variant, cfg] : spec.runs) {
    const std::string dir = run_dir_of(options, spec, variant, cfg.train.seed);
    if (const auto problem = reuse_problem(dir, cfg); !problem.empty())
      stale.push_back(dir + ": " + problem);
  }
  if (!stale.empty()) {
    std::string message = "cannot reuse " + std::to_string(stale.size()) + " run director" +
                          (stale.size() == 1 ? "y" : "ies") + ":";
    for (const auto& s : stale) message += "\n  " + s;
    throw core::Error(core::ErrorClass::kConfig,
                      message + "\ndelete them, or pass another --runs-dir");
  }
  for (const auto& [variant, cfg] : spec.runs) {
    const std::string dir = run_dir_of(options, spec, variant, cfg.train.seed);
    if (fs::exists(dir + "/done")) {
      core::log_info("{}: done, skipped", cfg.name);
      continue;
    }
    if (options.collect) {
      core::log_warn("{}: not finished ({}), left out of the table", cfg.name, dir);
      continue;
    }
    todo.emplace_back(dir, cfg.name);
  }
  std::set<std::string> trained_here;
  for (const auto& [dir, name] : todo) trained_here.insert(dir);
  std::vector<RunOrigin> origins;  // the table's runs, for the results file's "runs:" line
  if (jobs > 1 && !options.ais_binary.empty() && todo.size() > 1) {
    // Independent runs in parallel processes, the cores split between them.
    std::vector<pid_t> running;
    std::map<pid_t, std::pair<std::string, std::chrono::steady_clock::time_point>> started_runs;
    int failures = 0;
    auto wait_one = [&] {
      pid_t pid = 0;
      const int rc = spawn_and_wait_any(running, &pid);
      if (auto it = started_runs.find(pid); it != started_runs.end()) {
        if (rc == 0)
          write_run_provenance(it->second.first, result.provenance,
                               seconds_since(it->second.second));
        started_runs.erase(it);
      }
      return rc;
    };
    for (const auto& [variant, cfg] : spec.runs) {
      const std::string dir = run_dir_of(options, spec, variant, cfg.train.seed);
      if (fs::exists(dir + "/done")) continue;
      auto child_cfg = cfg;
      child_cfg.train.threads = std::max(1, hw / jobs);
      fs::create_directories(dir);
      const std::string cfg_path = dir + "/config.yaml";
      core::write_file_atomic(
          cfg_path, config::Document::from_string(to_json(child_cfg).dump()).dump() + "\n");
      while (static_cast<int>(running.size()) >= jobs) failures += wait_one() != 0;
      std::vector<std::string> args = {options.ais_binary, "train", "--config", cfg_path,
                                       "--run-dir",        dir,     "--resume", "--quiet"};
      std::vector<char*> argv;
      for (auto& a : args) argv.push_back(a.data());
      argv.push_back(nullptr);
      pid_t pid = 0;
      if (posix_spawn(&pid, options.ais_binary.c_str(), nullptr, nullptr, argv.data(), environ) !=
          0) {
        throw core::Error(core::ErrorClass::kGeneric, "cannot start '" + options.ais_binary + "'");
      }
      core::log_info("{}: training in process {}", cfg.name, pid);
      running.push_back(pid);
      started_runs[pid] = {dir, std::chrono::steady_clock::now()};
    }
    while (!running.empty()) failures += wait_one() != 0;
    if (failures > 0)
      throw core::Error(core::ErrorClass::kGeneric,
                        fmt::format("{} training run(s) failed", failures));
  }

  // Data is prepared once per distinct data section.
  std::map<std::string, std::shared_ptr<PreparedData>> data_cache;
  std::map<std::string, std::vector<EvalSetData>> set_cache;
  auto data_for = [&](const RunConfig& cfg) {
    const std::string key = to_json(cfg).at("data").dump();
    auto& slot = data_cache[key];
    if (!slot) slot = std::make_shared<PreparedData>(load_training_data(cfg));
    return slot;
  };
  auto sets_for = [&](const RunConfig& cfg,
                      const PreparedData& data) -> const std::vector<EvalSetData>& {
    const auto j = to_json(cfg);
    const std::string key =
        j.at("data").dump() + j.at("eval").dump() + j.at("schedule").at("dba").dump();
    auto it = set_cache.find(key);
    if (it == set_cache.end()) it = set_cache.emplace(key, build_eval_sets(cfg, data)).first;
    return it->second;
  };

  std::map<std::string, std::shared_ptr<eval::Lafan1Benchmark>> lafan1_cache;
  auto lafan1_for = [&](const RunConfig& cfg) -> std::shared_ptr<eval::Lafan1Benchmark> {
    if (std::find(cfg.eval.sets.begin(), cfg.eval.sets.end(), "lafan1") == cfg.eval.sets.end())
      return nullptr;
    auto& slot = lafan1_cache[cfg.eval.lafan1_folder];
    if (!slot)
      slot = std::make_shared<eval::Lafan1Benchmark>(eval::load_lafan1(cfg.eval.lafan1_folder));
    result.lafan1_windows = slot->test.size();
    return slot;
  };
  auto score_lafan1 = [&](const std::string& row, const eval::Lafan1Benchmark& bench,
                          const eval::Lafan1Predictor& predictor, nlohmann::json* cache) {
    if (cache && cache->contains("lafan1")) {
      for (const auto& g : (*cache)["lafan1"]) {
        result.lafan1[row][g["gap"].get<int64_t>()].push_back(
            {g["l2p"].get<double>(), g["l2q"].get<double>(), g["npss"].get<double>()});
      }
      return false;
    }
    nlohmann::json gaps = nlohmann::json::array();
    for (const auto& r : eval::evaluate_lafan1(bench, predictor)) {
      result.lafan1[row][r.gap].push_back({r.l2p, r.l2q, r.npss});
      gaps.push_back({{"gap", r.gap},
                      {"l2p", r.l2p},
                      {"l2q", r.l2q},
                      {"npss", r.npss},
                      {"windows", r.windows}});
    }
    if (cache) (*cache)["lafan1"] = gaps;
    return true;
  };

  for (const auto& [variant, cfg] : spec.runs) {
    const std::string dir = run_dir_of(options, spec, variant, cfg.train.seed);
    if (options.collect && !fs::exists(dir + "/done")) continue;
    auto data = data_for(cfg);
    const std::string row = row_of(variant);
    if (!fs::exists(dir + "/done")) {
      TrainerOptions to;
      to.run_dir = dir;
      to.resume = true;
      to.quiet = options.quiet;
      if (options.on_log) {
        const std::string name = cfg.name;
        to.on_log = [&options, name](const nlohmann::json& j) { options.on_log(name, j); };
      }
      const auto train_start = std::chrono::steady_clock::now();
      auto tr = train(cfg, *data, to);
      if (tr.interrupted)
        throw core::Error(core::ErrorClass::kGeneric, cfg.name + " was interrupted");
      write_run_provenance(dir, result.provenance, seconds_since(train_start));
    }
    origins.push_back(read_run_origin(dir, trained_here.count(dir) == 0));
    // 2. Evaluate (cached in the run directory), in the precision the run trained in.
    const models::PrecisionGuard eval_precision(
        models::resolve_precision(cfg.train.precision));
    const std::string eval_path = dir + "/eval.json";
    nlohmann::json ev;
    if (fs::exists(eval_path)) {
      try {
        ev = nlohmann::json::parse(core::read_text_file(eval_path));
      } catch (const nlohmann::json::exception& e) {
        // A cache: a damaged one is recomputed (and rewritten atomically), never trusted.
        core::log_warn("{} is corrupt ({}); evaluating again", eval_path, e.what());
        ev = nlohmann::json();
      }
    }
    const auto& sets = sets_for(cfg, *data);
    bool changed = false;
    eval::Predictor predictor;
    for (const auto& set : sets) {
      // eval.json files written before per-sequence scores were kept are evaluated again.
      if (!ev.contains(set.name) || !ev[set.name].contains("stl1_sequences")) {
        if (!predictor) predictor = checkpoint_predictor(dir + "/best.ckpt");
        const auto start = std::chrono::steady_clock::now();
        const auto s = evaluate(predictor, data->schema, set, cfg.eval.batch_size);
        // Inference time per sequence (e.g. a diffusion sampler's cost), kept beside the scores.
        const double per_sequence =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() /
            static_cast<double>(std::max<int64_t>(1, s.sequences));
        core::log_info("{} {}: {:.3f} s per sequence", cfg.name, set.name, per_sequence);
        ev[set.name] = {{"stl1", s.stl1},
                        {"npss", s.npss},
                        {"l1", s.l1},
                        {"sequences", s.sequences},
                        {"frames", s.frames},
                        {"keyposes", s.keyposes},
                        {"seconds_per_sequence", per_sequence},
                        {"stl1_sequences", s.stl1_per_sequence}};
        const auto parts = eval::stl1_by_controller(s, data->schema);
        if (!parts.empty())
          ev[set.name]["largest_stl1_controller"] = {{"controller", parts.front().controller},
                                                     {"share", parts.front().share}};
        changed = true;
      }
      SetScore score;
      score.stl1 = ev[set.name]["stl1"].get<double>();
      score.npss = ev[set.name]["npss"].get<double>();
      score.l1 = ev[set.name]["l1"].get<double>();
      score.stl1_per_sequence = ev[set.name]["stl1_sequences"].get<std::vector<double>>();
      result.scores[row][set.name].push_back(score);
      result.columns[row][set.name].push_back(column_of(variant));
    }
    if (auto bench = lafan1_for(cfg)) {
      if (!predictor) predictor = checkpoint_predictor(dir + "/best.ckpt");
      changed |= score_lafan1(
          row, *bench, eval::lafan1_from_predictor(predictor, data->schema, data->normalizer), &ev);
    }
    if (changed) core::write_file_atomic(eval_path, ev.dump(2) + "\n");
    if (cfg.train.seed == spec.runs.front().second.train.seed && !data->val.empty()) {
      // The curve plot of one fixed validation clip (its first window, DBA keys) per variant.
      const int clip = data->val.front();
      const int64_t len = std::min<int64_t>(cfg.data.eval_window, data->clips[clip].num_frames());
      const auto pose = window_pose(*data, clip, 0, len);
      const std::string png =
          (fs::path(options.results_dir) / (spec.name + "_" + variant + "_curves.png")).string();
      try {
        fs::create_directories(options.results_dir);
        infer::plot_sequence_curves(
            dir + "/best.ckpt", pose, schedules::dba_keyposes(pose),
            variant + ": " + data->clips[clip].name + " (validation, DBA keys)", png);
      } catch (const std::exception& e) {
        core::log_warn("no curve plot for {}: {}", variant, e.what());
      }
    }
    if (std::find(result.rows.begin(), result.rows.end(), row) == result.rows.end())
      result.rows.push_back(row);
    for (const auto& set : sets) {
      if (std::find(result.sets.begin(), result.sets.end(), set.name) == result.sets.end())
        result.sets.push_back(set.name);
    }
  }
  // 3. Classical baselines on the sets of every distinct data + evaluation section (e.g. the
  // generated data and LaFAN1), each scored once.
  std::set<std::string> baseline_groups;
  // The LaFAN1 benchmark is the same test windows whatever the training data (e.g. with and
  // without mirroring): each baseline is scored on it once, not once per data section.
  std::set<std::string> lafan1_scored;
  for (const auto& [variant, cfg] : spec.runs) {
    const auto j = to_json(cfg);
    if (!baseline_groups.insert(j.at("data").dump() + j.at("eval").dump()).second) continue;
    auto data = data_for(cfg);
    const auto& sets = sets_for(cfg, *data);
    auto bench = lafan1_for(cfg);
    const std::string group = std::to_string(baseline_groups.size());
    for (const auto& b : spec.baselines) {
      auto predictor = eval::make_baseline(b);
      for (const auto& set : sets) {
        result.scores[b][set.name].push_back(
            evaluate(predictor, data->schema, set, cfg.eval.batch_size));
        result.columns[b][set.name].push_back(group);
      }
      if (bench && lafan1_scored.insert(cfg.eval.lafan1_folder + "\n" + b).second) {
        // The benchmark's own Zero-V and Interp where it defines them (as ais eval scores them);
        // the other baselines through the pose space like a model.
        auto benchmark = eval::lafan1_baseline(b);
        score_lafan1(b, *bench,
                     benchmark
                         ? *benchmark
                         : eval::lafan1_from_predictor(predictor, data->schema, data->normalizer),
                     nullptr);
      }
      if (std::find(result.rows.begin(), result.rows.end(), b) == result.rows.end())
        result.rows.push_back(b);
    }
  }
  // 4. The paper's claims, from the per-sequence scores.
  for (const auto& claim : spec.claims) {
    ClaimResult cr;
    cr.claim = claim;
    const auto& sets = claim.sets.empty() ? result.sets : claim.sets;
    for (const auto& set : sets) {
      std::string verdict = "reproduced";
      bool complete = true;
      const auto scores_of = [&](const std::string& row) {
        SeedSequenceScores out;
        if (auto it = result.scores.find(row); it != result.scores.end() && it->second.count(set)) {
          for (const auto& s : it->second.at(set)) out.push_back(s.stl1_per_sequence);
        }
        return out;
      };
      for (const auto& a : claim.better) {
        for (const auto& b : claim.than) {
          const auto sa = scores_of(a), sb = scores_of(b);
          if (sa.empty() || sb.empty()) {
            complete = false;
            continue;
          }
          const std::string key =
              claim.name + "/" + a + "/" + b + "/" + set;  // fixes the bootstrap's draws
          auto pair = compare_pair(sa, sb, models::fnv1a64(key.data(), key.size()));
          pair.better = a;
          pair.than = b;
          pair.set = set;
          if (pair.verdict == "not reproduced") verdict = "not reproduced";
          if (pair.verdict == "undecided" && verdict == "reproduced") verdict = "undecided";
          cr.pairs.push_back(pair);
        }
      }
      cr.verdict[set] = complete ? verdict : "incomplete (rows missing)";
    }
    result.claims.push_back(std::move(cr));
  }
  result.provenance.wall_seconds = seconds_since(started);
  result.provenance.runs = describe_run_origins(origins);
  result.provenance.load_end = core::machine_info().load1;
  result.markdown = format_markdown(result, spec.name + " (" + spec.scale + ")");
  result.csv = format_csv(result);
  if (options.task >= 0) return result;  // array tasks leave the table to --collect
  fs::create_directories(options.results_dir);
  const std::string base = experiment_results_base(spec, options);
  core::write_file_atomic(base + ".md", result.markdown);
  core::write_file_atomic(base + ".csv", result.csv);
  return result;
}

std::string experiment_results_base(const ExperimentSpec& spec, const ExperimentOptions& options) {
  return (fs::path(options.results_dir) / (spec.name + "-" + spec.scale)).string();
}

namespace {
std::pair<double, double> mean_std(const std::vector<double>& v) {
  if (v.empty()) return {NAN, NAN};
  double m = 0;
  for (double x : v) m += x;
  m /= static_cast<double>(v.size());
  double s = 0;
  for (double x : v) s += (x - m) * (x - m);
  return {m, v.size() > 1 ? std::sqrt(s / static_cast<double>(v.size() - 1)) : 0.0};
}
std::vector<double> column(const std::vector<SetScore>& scores, bool npss) {
  std::vector<double> out;
  for (const auto& s : scores) out.push_back(npss ? s.npss : s.stl1);
  return out;
}
/// What one table cell summarises: a value per seed or, for a row scored on several columns of
/// the set (ROW@FOLD variants), each column's mean over its seeds.
std::vector<double> cell_values(const ExperimentResult& r, const std::string& row,
                                const std::string& set, bool npss) {
  const auto& scores = r.scores.at(row).at(set);
  std::vector<std::string> columns;
  if (auto it = r.columns.find(row); it != r.columns.end() && it->second.count(set))
    columns = it->second.at(set);
  std::map<std::string, std::vector<double>> by_column;
  for (size_t i = 0; i < scores.size(); ++i)
    by_column[i < columns.size() ? columns[i] : ""].push_back(npss ? scores[i].npss
                                                                   : scores[i].stl1);
  if (by_column.size() <= 1) return column(scores, npss);
  std::vector<double> out;
  for (const auto& [name, values] : by_column) out.push_back(mean_std(values).first);
  return out;
}
bool has_columns(const ExperimentResult& r) {
  for (const auto& [row, sets] : r.columns) {
    for (const auto& [set, columns] : sets) {
      if (std::set<std::string>(columns.begin(), columns.end()).size() > 1) return true;
    }
  }
  return false;
}
std::string pretty_set(const std::string& s) {
  if (s == "algo") return "Algo.";
  if (s == "rand") return "Rand.";
  if (s == "prod") return "Prod.";
  return s;
}
}  // namespace

std::string format_markdown(const ExperimentResult& r, const std::string& title) {
  std::string out = "### " + title + "\n";
  if (const auto lines = core::provenance_lines(r.provenance, "- "); !lines.empty()) {
    out += "\n<!-- written by ais run: do not edit by hand -->\n" + lines;
  }
  if (r.sets.empty()) out += "\n(no Algo/Rand/Prod sets)\n";
  if (!r.sets.empty()) out += "\n| Model |";
  std::string rule = "|---|";
  for (const auto& s : r.sets) {
    out += " " + pretty_set(s) + " STL1 ↓ | " + pretty_set(s) + " NPSS ↓ |";
    rule += "---|---|";
  }
  if (!r.sets.empty()) out += "\n" + rule + "\n";
  // Best (lowest mean) per column.
  std::map<std::string, double> best;
  for (const auto& row : r.rows) {
    for (const auto& s : r.sets) {
      for (bool npss : {false, true}) {
        auto it = r.scores.find(row);
        if (it == r.scores.end() || !it->second.count(s)) continue;
        const double m = mean_std(cell_values(r, row, s, npss)).first;
        const std::string key = s + (npss ? "/npss" : "/stl1");
        if (!best.count(key) || m < best[key]) best[key] = m;
      }
    }
  }
  for (const auto& row : r.rows) {
    if (r.sets.empty()) break;
    out += "| " + row + " |";
    for (const auto& s : r.sets) {
      for (bool npss : {false, true}) {
        auto it = r.scores.find(row);
        if (it == r.scores.end() || !it->second.count(s)) {
          out += " – |";
          continue;
        }
        const auto values = cell_values(r, row, s, npss);
        const auto [m, sd] = mean_std(values);
        std::string cell =
            values.size() > 1 ? fmt::format("{:.3f} ± {:.3f}", m, sd) : fmt::format("{:.3f}", m);
        if (m == best[s + (npss ? "/npss" : "/stl1")]) cell = "**" + cell + "**";
        out += " " + cell + " |";
      }
    }
    out += "\n";
  }
  if (has_columns(r)) {
    out +=
        "\nA row scored on several folds (variants ROW@FOLD; for a baseline, its data groups) "
        "shows the mean ± std over its folds, each fold's figure being its mean over the seeds.\n";
  }
  if (!r.claims.empty()) {
    out +=
        "\n#### The paper's claims\n\nPaired per-sequence STL1 differences (row − other) over "
        "seeds × "
        "held-out sequences; mean and bootstrap 95 % interval (seeds and sequences resampled). "
        "Reproduced: the interval lies below 0; not reproduced: above 0; undecided: it contains "
        "0.\n";
    for (const auto& c : r.claims) {
      out += "\n**" + c.claim.text + "** (`" + c.claim.name + "`):";
      for (const auto& [set, verdict] : c.verdict)
        out += " " + pretty_set(set) + " " + verdict + ";";
      out.back() = '\n';
      out +=
          "\n| row | other | set | mean difference | 95 % interval | seeds × sequences | verdict "
          "|\n"
          "|---|---|---|---|---|---|---|\n";
      for (const auto& p : c.pairs) {
        out += fmt::format("| {} | {} | {} | {:+.4f} | [{:+.4f}, {:+.4f}] | {} × {} | {} |\n",
                           p.better, p.than, pretty_set(p.set), p.mean_difference, p.low, p.high,
                           p.seeds, p.sequences, p.verdict);
      }
    }
  }
  if (r.lafan1.empty()) return out;
  // LaFAN1 protocol: L2P, L2Q, NPSS per gap, best (lowest mean) in bold.
  std::set<int64_t> gaps;
  for (const auto& [row, per_gap] : r.lafan1) {
    for (const auto& [g, v] : per_gap) gaps.insert(g);
  }
  out += fmt::format("\n### LaFAN1 ({} subject-5 windows)\n\n| Model |", r.lafan1_windows);
  std::string rule2 = "|---|";
  for (const char* metric : {"L2P", "L2Q", "NPSS"}) {
    for (int64_t g : gaps) {
      out += fmt::format(" {} {} |", metric, g);
      rule2 += "---|";
    }
  }
  out += "\n" + rule2 + "\n";
  auto values_of = [&](const std::string& row, int64_t g, int m) {
    std::vector<double> v;
    for (const auto& x : r.lafan1.at(row).at(g)) v.push_back(x[m]);
    return v;
  };
  auto mean_of = [&](const std::string& row, int64_t g, int m) {
    return mean_std(values_of(row, g, m)).first;
  };
  for (const auto& row : r.rows) {
    if (!r.lafan1.count(row)) continue;
    out += "| " + row + " |";
    for (int m = 0; m < 3; ++m) {
      for (int64_t g : gaps) {
        if (!r.lafan1.at(row).count(g)) {
          out += " – |";
          continue;
        }
        double best_value = INFINITY;
        for (const auto& [other, per_gap] : r.lafan1) {
          if (per_gap.count(g)) best_value = std::min(best_value, mean_of(other, g, m));
        }
        // Mean ± std over the seeds (a baseline, scored once, has no std).
        const auto values = values_of(row, g, m);
        const auto [v, sd] = mean_std(values);
        std::string cell = values.size() > 1
                               ? fmt::format(m == 2 ? "{:.4f} ± {:.4f}" : "{:.3f} ± {:.3f}", v, sd)
                               : fmt::format(m == 2 ? "{:.4f}" : "{:.3f}", v);
        if (v == best_value) cell = "**" + cell + "**";
        out += " " + cell + " |";
      }
    }
    out += "\n";
  }
  return out;
}

std::string format_csv(const ExperimentResult& r) {
  std::string out =
      core::provenance_lines(r.provenance, "# ") + "model,set,metric,mean,std,seeds\n";
  for (const auto& row : r.rows) {
    for (const auto& s : r.sets) {
      auto it = r.scores.find(row);
      if (it == r.scores.end() || !it->second.count(s)) continue;
      for (bool npss : {false, true}) {
        const auto values = cell_values(r, row, s, npss);
        const auto [m, sd] = mean_std(values);
        out += fmt::format("{},{},{},{:.6f},{:.6f},{}\n", row, s, npss ? "npss" : "stl1", m, sd,
                           values.size());
      }
    }
  }
  for (const auto& [row, per_gap] : r.lafan1) {
    for (const auto& [g, values] : per_gap) {
      const char* names[] = {"l2p", "l2q", "npss"};
      for (int m = 0; m < 3; ++m) {
        std::vector<double> v;
        for (const auto& x : values) v.push_back(x[m]);
        const auto [mean, sd] = mean_std(v);
        out += fmt::format("{},lafan1_gap{},{},{:.6f},{:.6f},{}\n", row, g, names[m], mean, sd,
                           v.size());
      }
    }
  }
  return out;
}

}  // namespace aislib::train
