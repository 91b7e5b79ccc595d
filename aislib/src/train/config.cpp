#include "aislib/train/config.h"

#include <yaml-cpp/yaml.h>

#include <filesystem>
#include <functional>
#include <nlohmann/json.hpp>
#include <regex>

#include "aislib/config/paths.h"
#include "aislib/core/error.h"
#include "aislib/models/builder.h"
#include "aislib/models/precision.h"

namespace fs = std::filesystem;

namespace aislib::train {
namespace {

using config::Bounds;
using config::Section;

DataConfig read_data(Section s) {
  DataConfig c;
  c.source = s.choice("source", c.source, {"generated", "files"}, "data source");
  c.paths = s.strings("paths", {});
  c.prefer = s.choice("prefer", c.prefer, {"auto", "bvh", "curves"}, "file preference");
  c.on_bad_file = s.choice("on_bad_file", c.on_bad_file, {"error", "skip"}, "bad-file policy");
  Section g = s.section("generator");
  c.hours = g.number("hours", c.hours, Bounds<double>{0.0, 1000.0, false});
  if (g.has("hours") && c.hours <= 0) g.report("hours", "must be > 0");
  c.pose_dim = g.integer("pose_dim", c.pose_dim, Bounds<int64_t>::between(8, 4096));
  c.generator_seed = static_cast<uint64_t>(g.integer("seed", 1, Bounds<int64_t>::at_least(0)));
  c.style = g.string("style", c.style);
  g.finish();
  c.window = s.integer("window", c.window, Bounds<int64_t>::between(4, 100000));
  c.eval_window = s.integer("eval_window", c.window, Bounds<int64_t>::between(4, 100000));
  c.eval_stride = s.integer("eval_stride", c.eval_window, Bounds<int64_t>::at_least(1));
  c.test_fraction = s.number("test_fraction", c.test_fraction, Bounds<double>::half_open(0.0, 1.0));
  c.test_pattern = s.string("test_pattern", c.test_pattern);
  c.val_fraction = s.number("val_fraction", c.val_fraction, Bounds<double>::half_open(0.0, 1.0));
  c.val_group = s.string("val_group", c.val_group);
  const auto check_regex = [&s](const char* key, const std::string& pattern) {
    try {
      (void)std::regex(pattern, std::regex::ECMAScript);
    } catch (const std::regex_error& e) {
      s.report(key, "'" + pattern + "' is not a regular expression: " + e.what());
    }
  };
  check_regex("test_pattern", c.test_pattern);
  check_regex("val_group", c.val_group);
  c.split_seed = static_cast<uint64_t>(s.integer("split_seed", 0, Bounds<int64_t>::at_least(0)));
  c.mirror = s.boolean("mirror", c.mirror);
  c.mirror_world_axis = s.choice("mirror_world_axis", c.mirror_world_axis, {"x", "y", "z"}, "axis");
  c.mirror_local_axis =
      s.choice("mirror_local_axis", c.mirror_local_axis, {"auto", "x", "y", "z"}, "axis");
  c.facing_frame = s.integer("facing_frame", c.facing_frame, Bounds<int64_t>::between(-1, 100000));
  if (c.facing_frame >= c.window) {
    s.report("facing_frame", "must be below data.window (" + std::to_string(c.window) + "), got " +
                                 std::to_string(c.facing_frame));
  }
  if (c.source == "files" && c.paths.empty())
    s.report("paths", "data.source is 'files' but no paths are given");
  s.finish();
  return c;
}

TrainConfig read_train(Section s) {
  TrainConfig c;
  c.steps = s.integer("steps", c.steps, Bounds<int64_t>::at_least(1));
  c.batch_size = s.integer("batch_size", c.batch_size, Bounds<int64_t>::at_least(1));
  Section o = s.section("optim");
  c.optim.optimizer = o.choice("optimizer", c.optim.optimizer, {"adam", "adamw"}, "optimizer");
  c.optim.lr = o.number("lr", c.optim.lr, Bounds<double>{0.0, 10.0, false});
  if (o.has("lr") && c.optim.lr <= 0) o.report("lr", "must be > 0");
  c.optim.weight_decay =
      o.number("weight_decay", c.optim.weight_decay, Bounds<double>::at_least(0.0));
  c.optim.beta1 = o.number("beta1", c.optim.beta1, Bounds<double>::half_open(0.0, 1.0));
  c.optim.beta2 = o.number("beta2", c.optim.beta2, Bounds<double>::half_open(0.0, 1.0));
  c.optim.warmup_steps =
      o.integer("warmup_steps", c.optim.warmup_steps, Bounds<int64_t>::at_least(0));
  c.optim.lr_schedule =
      o.choice("lr_schedule", c.optim.lr_schedule, {"cosine", "step", "constant"}, "lr schedule");
  c.optim.step_every = o.integer("step_every", c.optim.step_every, Bounds<int64_t>::at_least(1));
  c.optim.step_gamma =
      o.number("step_gamma", c.optim.step_gamma, Bounds<double>::between(0.0, 1.0));
  c.optim.min_lr_ratio =
      o.number("min_lr_ratio", c.optim.min_lr_ratio, Bounds<double>::between(0.0, 1.0));
  c.optim.grad_clip = o.number("grad_clip", c.optim.grad_clip, Bounds<double>::at_least(0.0));
  o.finish();
  c.loss = s.choice("loss", c.loss, {"uncertainty", "l1"}, "loss");
  c.loss_frames = s.choice("loss_frames", c.loss_frames, {"all", "non_keyposes"}, "loss frame set");
  c.loss_reduction = s.choice("loss_reduction", c.loss_reduction,
                              {"frames", "sequences", "inverse_length"}, "loss reduction");
  c.fk_loss_weight = s.number("fk_loss_weight", c.fk_loss_weight, Bounds<double>::at_least(0.0));
  c.val_metric = s.choice("val_metric", c.val_metric, val_metric_names(), "validation metric");
  c.val_every = s.integer("val_every", c.val_every, Bounds<int64_t>::at_least(1));
  c.val_at_start = s.boolean("val_at_start", c.val_at_start);
  c.log_every = s.integer("log_every", c.log_every, Bounds<int64_t>::at_least(1));
  c.early_stop_patience = s.integer("early_stop_patience", 0, Bounds<int64_t>::at_least(0));
  c.seed = static_cast<uint64_t>(s.integer("seed", 0, Bounds<int64_t>::at_least(0)));
  c.workers = s.integer("workers", c.workers, Bounds<int64_t>::between(1, 64));
  c.prefetch = s.integer("prefetch", c.prefetch, Bounds<int64_t>::between(1, 256));
  c.threads = s.integer("threads", c.threads, Bounds<int64_t>::between(0, 1024));
  c.precision = s.choice("precision", c.precision, models::precision_names(), "precision");
  s.finish();
  return c;
}

EvalConfig read_eval(Section s) {
  EvalConfig c;
  c.sets = s.strings("sets", c.sets);
  for (const auto& set : c.sets) {
    if (set != "algo" && set != "rand" && set != "prod" && set != "lafan1") {
      s.report("sets", "unknown evaluation set '" + set + "' (known: algo, rand, prod, lafan1)");
    }
  }
  c.lafan1_folder = s.string("lafan1_folder", c.lafan1_folder);
  c.rand_ratio = s.number("rand_ratio", c.rand_ratio, Bounds<double>::half_open(0.0, 1.0));
  c.seed = static_cast<uint64_t>(s.integer("seed", 1234, Bounds<int64_t>::at_least(0)));
  c.batch_size = s.integer("batch_size", c.batch_size, Bounds<int64_t>::at_least(1));
  s.finish();
  return c;
}

/// Deep merge: values of `over` replace those of `base`; mappings merge key by key.
YAML::Node merge(const YAML::Node& base, const YAML::Node& over) {
  if (!base.IsMap() || !over.IsMap()) return YAML::Clone(over);
  YAML::Node out = YAML::Clone(base);
  for (const auto& kv : over) {
    const std::string key = kv.first.Scalar();
    out[key] = out[key] ? merge(out[key], kv.second) : YAML::Clone(kv.second);
  }
  return out;
}

YAML::Node load_with_defaults(const std::string& path, int depth) {
  if (depth > 16)
    throw core::Error(core::ErrorClass::kConfig,
                      path + ": defaults nested deeper than 16 files (a cycle?)");
  YAML::Node node;
  try {
    node = YAML::Load(core::read_text_file(path));
  } catch (const YAML::Exception& e) {
    throw core::ParseError(path, e.mark.line >= 0 ? e.mark.line + 1 : 0, e.msg);
  }
  if (!node.IsMap()) throw core::ParseError(path, 1, "the top level of a config must be a mapping");
  YAML::Node defaults = node["defaults"];
  if (!defaults) return node;
  std::vector<std::string> files;
  if (defaults.IsScalar()) files.push_back(defaults.Scalar());
  if (defaults.IsSequence()) {
    for (const auto& d : defaults) files.push_back(d.Scalar());
  }
  YAML::Node merged(YAML::NodeType::Map);
  for (const auto& f : files) {
    const fs::path p = fs::path(f).is_absolute() ? fs::path(f) : fs::path(path).parent_path() / f;
    merged = merge(merged, load_with_defaults(p.string(), depth + 1));
  }
  node.remove("defaults");
  return merge(merged, node);
}

}  // namespace

const std::vector<std::string>& val_metric_names() {
  static const std::vector<std::string> names = {"stl1", "keyframe_sets", "lafan1_l2p"};
  return names;
}

std::string val_metric_label(const std::string& val_metric) {
  return val_metric == "stl1" ? "STL1" : val_metric;
}

namespace {
/// min_gap, max_gap and weighting of a schedule's gap (transition, random_gap), in place.
void read_gap_range(Section& s, int64_t& min_gap, int64_t& max_gap, std::string& weighting) {
  min_gap = s.integer("min_gap", min_gap, Bounds<int64_t>::at_least(1));
  max_gap = s.integer("max_gap", max_gap, Bounds<int64_t>::at_least(1));
  weighting = s.choice("weighting", weighting, {"uniform", "inverse"}, "weighting");
  if (max_gap < min_gap) {
    s.report("max_gap", "must be >= min_gap (" + std::to_string(min_gap) + "), got " +
                            std::to_string(max_gap));
  }
}
}  // namespace

schedules::ScheduleOptions read_schedule_options(Section s) {
  schedules::ScheduleOptions o;
  o.name = s.choice("name", o.name, schedules::schedule_names(), "schedule");
  o.augmentation = static_cast<int>(s.integer("augmentation", 0, Bounds<int64_t>::between(0, 3)));
  o.ratio = s.number("ratio", o.ratio, Bounds<double>::half_open(0.0, 1.0));
  o.interval = s.integer("interval", o.interval, Bounds<int64_t>::at_least(1));
  o.lafan1_gap = s.integer("lafan1_gap", o.lafan1_gap, Bounds<int64_t>::at_least(-1));
  o.lafan1_context = s.integer("lafan1_context", o.lafan1_context, Bounds<int64_t>::at_least(1));
  Section tr = s.section("transition");
  o.transition.context = tr.integer("context", o.transition.context, Bounds<int64_t>::at_least(1));
  read_gap_range(tr, o.transition.min_gap, o.transition.max_gap, o.transition.weighting);
  tr.finish();
  Section rg = s.section("random_gap");
  o.random_gap.probability =
      rg.number("probability", o.random_gap.probability, Bounds<double>::between(0.0, 1.0));
  read_gap_range(rg, o.random_gap.min_gap, o.random_gap.max_gap, o.random_gap.weighting);
  o.random_gap.dense_context = rg.boolean("dense_context", o.random_gap.dense_context);
  o.random_gap.truncate = rg.boolean("truncate", o.random_gap.truncate);
  rg.finish();
  Section d = s.section("dba");
  o.dba.sigma0 = d.number("sigma0", o.dba.sigma0, Bounds<double>{0.01, 1000.0, false});
  o.dba.num_scales =
      static_cast<int>(d.integer("num_scales", o.dba.num_scales, Bounds<int64_t>::between(1, 64)));
  o.dba.min_scales =
      static_cast<int>(d.integer("min_scales", o.dba.min_scales, Bounds<int64_t>::between(1, 64)));
  o.dba.rest_threshold =
      d.number("rest_threshold", o.dba.rest_threshold, Bounds<double>::at_least(0.0));
  o.dba.track_radius =
      d.number("track_radius", o.dba.track_radius, Bounds<double>{0.0, 1000.0, false});
  o.dba.min_gap = d.integer("min_gap", o.dba.min_gap, Bounds<int64_t>::at_least(1));
  d.finish();
  if (o.augmentation > 0) {
    // Checked here, not only when training starts, so that `ais run --list` reports it too.
    auto plain = o;
    plain.augmentation = 0;
    try {
      if (schedules::make_schedule(plain)->truncates())
        s.report("augmentation", "schedule '" + o.name +
                                     "' ends the sequence at its last keypose and takes no "
                                     "augmentation; set it to 0 (got " +
                                     std::to_string(o.augmentation) + ")");
    } catch (const std::exception&) {
      // The schedule's own fields are invalid; they are reported above.
    }
  }
  s.finish();
  return o;
}

nlohmann::json schedule_to_json(const schedules::ScheduleOptions& o) {
  return {{"name", o.name},
          {"augmentation", o.augmentation},
          {"ratio", o.ratio},
          {"interval", o.interval},
          {"lafan1_gap", o.lafan1_gap},
          {"lafan1_context", o.lafan1_context},
          {"transition",
           {{"context", o.transition.context},
            {"min_gap", o.transition.min_gap},
            {"max_gap", o.transition.max_gap},
            {"weighting", o.transition.weighting}}},
          {"random_gap",
           {{"probability", o.random_gap.probability},
            {"min_gap", o.random_gap.min_gap},
            {"max_gap", o.random_gap.max_gap},
            {"weighting", o.random_gap.weighting},
            {"dense_context", o.random_gap.dense_context},
            {"truncate", o.random_gap.truncate}}},
          {"dba",
           {{"sigma0", o.dba.sigma0},
            {"num_scales", o.dba.num_scales},
            {"min_scales", o.dba.min_scales},
            {"rest_threshold", o.dba.rest_threshold},
            {"track_radius", o.dba.track_radius},
            {"min_gap", o.dba.min_gap}}}};
}

RunConfig read_run_config(const config::Document& doc, const std::vector<std::string>& allow) {
  config::Diagnostics diag;
  Section root = doc.root(diag);
  RunConfig c;
  c.name = config::path_component(root, "name", c.name,
                                  /*nested=*/true);  // the default run directory is runs/<name>
  for (const auto& key : allow) root.allow(key);
  root.allow("defaults");
  c.data = read_data(root.section("data"));
  c.model = models::read_model_config(root.section("model"));
  c.schedule = read_schedule_options(root.section("schedule"));
  c.train = read_train(root.section("train"));
  c.eval = read_eval(root.section("eval"));
  root.finish();
  // Resolve data paths against the config file's folder, to absolute paths: the resolved config is
  // written into run directories (and read back from there by `ais train` under `ais run --jobs`),
  // where a path relative to the working directory would be resolved against the run directory.
  if (!root.base_dir().empty()) {
    auto resolve = [&](std::string& p) {
      if (!p.empty() && !fs::path(p).is_absolute())
        p = fs::absolute(fs::path(root.base_dir()) / p).lexically_normal().string();
    };
    for (auto& p : c.data.paths) resolve(p);
    resolve(c.eval.lafan1_folder);
  }
  if (c.eval.lafan1_folder.empty() && !c.data.paths.empty())
    c.eval.lafan1_folder = c.data.paths.front();
  diag.throw_if_any(doc.source());
  return c;
}

config::Document load_document(const std::string& path, const std::vector<std::string>& overrides) {
  YAML::Node node = load_with_defaults(path, 0);
  YAML::Emitter out;
  out << node;
  auto doc =
      config::Document::from_string(out.c_str(), path, fs::path(path).parent_path().string());
  for (const auto& o : overrides) doc.set(o);
  return doc;
}

RunConfig load_run_config(const std::string& path, const std::vector<std::string>& overrides) {
  return read_run_config(load_document(path, overrides));
}

nlohmann::json to_json(const RunConfig& c) {
  nlohmann::json data = {{"source", c.data.source},
                         {"paths", c.data.paths},
                         {"prefer", c.data.prefer},
                         {"on_bad_file", c.data.on_bad_file},
                         {"generator",
                          {{"hours", c.data.hours},
                           {"pose_dim", c.data.pose_dim},
                           {"seed", c.data.generator_seed},
                           {"style", c.data.style}}},
                         {"window", c.data.window},
                         {"eval_window", c.data.eval_window},
                         {"eval_stride", c.data.eval_stride},
                         {"test_fraction", c.data.test_fraction},
                         {"test_pattern", c.data.test_pattern},
                         {"val_fraction", c.data.val_fraction},
                         {"val_group", c.data.val_group},
                         {"split_seed", c.data.split_seed},
                         {"mirror", c.data.mirror},
                         {"mirror_world_axis", c.data.mirror_world_axis},
                         {"mirror_local_axis", c.data.mirror_local_axis},
                         {"facing_frame", c.data.facing_frame}};
  const auto& o = c.train.optim;
  nlohmann::json train = {{"steps", c.train.steps},
                          {"batch_size", c.train.batch_size},
                          {"optim",
                           {{"optimizer", o.optimizer},
                            {"lr", o.lr},
                            {"weight_decay", o.weight_decay},
                            {"beta1", o.beta1},
                            {"beta2", o.beta2},
                            {"warmup_steps", o.warmup_steps},
                            {"lr_schedule", o.lr_schedule},
                            {"step_every", o.step_every},
                            {"step_gamma", o.step_gamma},
                            {"min_lr_ratio", o.min_lr_ratio},
                            {"grad_clip", o.grad_clip}}},
                          {"loss", c.train.loss},
                          {"loss_frames", c.train.loss_frames},
                          {"loss_reduction", c.train.loss_reduction},
                          {"fk_loss_weight", c.train.fk_loss_weight},
                          {"val_metric", c.train.val_metric},
                          {"val_every", c.train.val_every},
                          {"val_at_start", c.train.val_at_start},
                          {"log_every", c.train.log_every},
                          {"early_stop_patience", c.train.early_stop_patience},
                          {"seed", c.train.seed},
                          {"workers", c.train.workers},
                          {"prefetch", c.train.prefetch},
                          {"threads", c.train.threads},
                          {"precision", c.train.precision}};
  nlohmann::json eval = {{"sets", c.eval.sets},
                         {"lafan1_folder", c.eval.lafan1_folder},
                         {"rand_ratio", c.eval.rand_ratio},
                         {"seed", c.eval.seed},
                         {"batch_size", c.eval.batch_size}};
  return {{"name", c.name},
          {"data", data},
          {"model", config::to_json(c.model)},
          {"schedule", schedule_to_json(c.schedule)},
          {"train", train},
          {"eval", eval}};
}

}  // namespace aislib::train
