#include "aislib/train/tune.h"

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <map>

#include "aislib/config/reader.h"

namespace aislib::train {
namespace {

using config::Bounds;
using config::Section;

std::string join(const std::vector<std::string>& items, const std::string& quote = "") {
  std::string out;
  for (const auto& s : items) out += (out.empty() ? "" : ", ") + quote + s + quote;
  return out;
}

/// Why a search may not set `key` ("" if it may): the experiment's own keys, the run's name, and
/// the two values every trial shares by design.
std::string reserved_key_problem(const std::string& key) {
  const std::string first = key.substr(0, key.find('.'));
  if (first == "experiment" || first == "tune" || first == "name" || first == "defaults") {
    return "not a run config key: '" + first + "' belongs to the experiment file";
  }
  if (key == "train.seed")
    return "every trial trains with the same seed (tune.seed), it is not searched";
  if (key == "train.val_metric") return "the objective sets it (tune.objective.metric)";
  return "";
}

/// A search parameter, the section it was read from (where its problems are reported), and
/// whether it read cleanly (only then is it checked against the run configs).
struct ParamAt {
  TuneParam param;
  Section parent;
  bool valid = true;
};

/// The YAML text of each item of a list, in flow style ("64", "adam", "[1, 2, 2]").
std::vector<std::string> item_texts(const std::string& raw, bool* is_list) {
  std::vector<std::string> out;
  YAML::Node node;
  try {
    node = YAML::Load(raw);
  } catch (const YAML::Exception&) {
  }
  *is_list = node.IsSequence();
  if (!*is_list) return out;
  for (const auto& item : node) {
    YAML::Emitter text;
    text << YAML::Flow << item;
    out.push_back(text.c_str());
  }
  return out;
}

ParamAt read_param(Section parent, const std::string& key, const config::Diagnostics& diag) {
  const size_t issues_before = diag.issues().size();
  ParamAt at{{}, parent};
  TuneParam& p = at.param;
  p.key = key;
  if (const auto problem = reserved_key_problem(key); !problem.empty()) parent.report(key, problem);
  Section s = parent.section(key);
  p.type = s.choice("type", "", {"float", "int", "categorical"}, "parameter type");
  if (!s.has("type")) s.report("type", "missing: float, int or categorical");
  if (p.type == "float" || p.type == "int") {
    const bool is_int = p.type == "int";
    for (const char* bound : {"low", "high"}) {
      if (!s.has(bound))
        s.report(bound, std::string("missing: the ") + bound + " end of the range");
    }
    p.low = is_int ? static_cast<double>(s.integer("low", 0)) : s.number("low", 0);
    p.high = is_int ? static_cast<double>(s.integer("high", 0)) : s.number("high", 0);
    p.log = s.boolean("log", false);
    p.step = is_int ? static_cast<double>(s.integer("step", 0, Bounds<int64_t>::at_least(1)))
                    : s.number("step", 0, Bounds<double>::at_least(0));
    if (s.has("step") && !is_int && p.step <= 0) s.report("step", "must be > 0");
    const bool empty = is_int ? p.high < p.low : p.high <= p.low;
    if (s.has("low") && s.has("high") && empty) {
      s.report("high", fmt::format("empty range: high ({}) must be {} low ({})", p.high,
                                   is_int ? "at least" : "above", p.low));
    }
    if (p.log && p.low <= 0 && s.has("low")) s.report("low", "must be > 0 with log: true");
    if (p.log && s.has("step")) s.report("step", "cannot be combined with log: true");
  } else if (p.type == "categorical") {
    bool is_list = false;
    s.allow("choices");
    p.choices = item_texts(s.raw("choices"), &is_list);
    if (!s.has("choices")) {
      s.report("choices", "missing: the list of values to choose from");
    } else if (!is_list) {
      s.report("choices", "expected a list of values");
    } else if (p.choices.empty()) {
      s.report("choices", "empty: give at least one value");
    }
    for (size_t i = 0; i < p.choices.size(); ++i) {
      if (std::find(p.choices.begin(), p.choices.begin() + i, p.choices[i]) !=
          p.choices.begin() + i) {
        s.report("choices", "'" + p.choices[i] + "' is listed twice");
      }
    }
  } else {
    for (const char* k : {"low", "high", "log", "step", "choices"}) s.allow(k);  // type is wrong
  }
  s.finish();
  at.valid = diag.issues().size() == issues_before;
  return at;
}

std::vector<ParamAt> read_space(Section space, const config::Diagnostics& diag) {
  std::vector<ParamAt> out;
  for (const auto& key : space.keys()) out.push_back(read_param(space, key, diag));
  space.finish();
  return out;
}

/// The values a parameter is checked with: the ends of its range, or every choice.
std::vector<std::string> probe_values(const TuneParam& p) {
  if (p.type == "categorical") return p.choices;
  if (p.type == "int")
    return {fmt::format("{}", static_cast<int64_t>(p.low)),
            fmt::format("{}", static_cast<int64_t>(p.high))};
  return {fmt::format("{:.17g}", p.low), fmt::format("{:.17g}", p.high)};
}

/// Checks each parameter against the run config of each study it belongs to: the problems a
/// value gives, said once for all the values (and variants) that give it.
void check_against_run_configs(
    const std::string& path, const TuneSpec& spec,
    const std::vector<std::pair<ParamAt, std::vector<std::string>>>& params) {
  const auto& studies = spec.studies;
  for (const auto& [at, variants] : params) {
    if (!at.valid || variants.empty()) continue;
    const auto values = probe_values(at.param);
    // message -> the (variant, value) pairs that give it
    std::map<std::string, std::vector<std::pair<std::string, std::string>>> found;
    for (const auto& variant : variants) {
      const auto study = std::find_if(studies.begin(), studies.end(),
                                      [&](const TuneStudy& s) { return s.variant == variant; });
      if (study == studies.end()) continue;
      for (const auto& value : values) {
        auto doc = load_document(path, spec.experiment.scale_overrides);
        try {
          for (const auto& o : tune_trial_overrides(spec, *study, {at.param.key + "=" + value}))
            doc.set(o);
          read_run_config(doc, {"experiment", "tune"});
        } catch (const config::ConfigError& e) {
          for (const auto& issue : e.issues()) {
            const std::string message = issue.path == at.param.key || issue.path.empty()
                                            ? issue.message
                                            : issue.path + ": " + issue.message;
            found[message].emplace_back(variant, value);
          }
        }
      }
    }
    for (const auto& [message, where] : found) {
      std::vector<std::string> which_values, which_variants;
      for (const auto& [variant, value] : where) {
        if (std::find(which_values.begin(), which_values.end(), value) == which_values.end())
          which_values.push_back(value);
        if (std::find(which_variants.begin(), which_variants.end(), variant) ==
            which_variants.end())
          which_variants.push_back(variant);
      }
      std::string prefix;
      if (which_variants.size() < variants.size())
        prefix += "variant " + join(which_variants, "'") + ": ";
      if (which_values.size() < values.size()) prefix += "with " + join(which_values, "'") + ": ";
      Section parent = at.parent;
      parent.report(at.param.key, prefix + message);
    }
  }
}

}  // namespace

TuneSpec read_tune(const std::string& path, const std::vector<std::string>& overrides_in) {
  const auto overrides = expand_override_files(overrides_in);
  std::vector<std::string> tune_overrides;
  for (const auto& o : overrides) {
    if (o.rfind("tune.", 0) == 0) tune_overrides.push_back(o);
  }
  TuneSpec spec;
  std::vector<config::Issue> issues;
  bool experiment_ok = true;
  try {
    spec.experiment = read_experiment(path, overrides);
  } catch (const config::ConfigError& e) {
    issues = e.issues();
    experiment_ok = false;
  }
  const auto doc = load_document(path, tune_overrides);
  config::Diagnostics diag;
  auto root = doc.root(diag);
  if (!root.has("tune"))
    root.report("tune", "missing: the experiment has no search space (docs/tuning.md)");
  auto t = root.section("tune");
  spec.trials = t.integer("trials", spec.trials, Bounds<int64_t>::at_least(1));
  const int64_t first_seed = experiment_ok && !spec.experiment.seeds.empty()
                                 ? static_cast<int64_t>(spec.experiment.seeds.front())
                                 : 0;
  spec.seed = static_cast<uint64_t>(t.integer("seed", first_seed, Bounds<int64_t>::at_least(0)));
  auto objective = t.section("objective");
  spec.metric =
      objective.choice("metric", spec.metric, val_metric_names(),
                       "validation metric");
  spec.direction =
      objective.choice("direction", spec.direction, {"minimize", "maximize"}, "direction");
  objective.finish();
  auto sampler = t.section("sampler");
  spec.sampler = sampler.choice("name", spec.sampler, {"tpe", "random"}, "sampler");
  spec.sampler_seed =
      static_cast<uint64_t>(sampler.integer("seed", 0, Bounds<int64_t>::at_least(0)));
  spec.sampler_startup_trials =
      sampler.integer("startup_trials", spec.sampler_startup_trials, Bounds<int64_t>::at_least(0));
  sampler.finish();
  auto pruner = t.section("pruner");
  spec.pruner = pruner.choice("name", spec.pruner, {"median", "none"}, "pruner");
  spec.pruner_startup_trials =
      pruner.integer("startup_trials", spec.pruner_startup_trials, Bounds<int64_t>::at_least(0));
  spec.pruner_warmup_steps =
      pruner.integer("warmup_steps", spec.pruner_warmup_steps, Bounds<int64_t>::at_least(0));
  pruner.finish();
  const auto common = read_space(t.section("space"), diag);
  std::vector<std::string> known_variants;
  for (const auto& v : spec.experiment.variants) known_variants.push_back(v.name);
  auto variants = t.section("variants");
  std::vector<std::pair<std::string, std::vector<ParamAt>>> own;
  for (const auto& name : variants.keys()) {
    if (experiment_ok &&
        std::find(known_variants.begin(), known_variants.end(), name) == known_variants.end()) {
      std::string message = "unknown variant '" + name + "'";
      if (const auto m = config::closest_match(name, known_variants); !m.empty())
        message += "; did you mean '" + m + "'?";
      variants.report(name, message + " (known: " + join(known_variants) + ")");
    }
    own.emplace_back(name, read_space(variants.section(name), diag));
  }
  variants.finish();
  t.finish();

  // One study per tuned variant: tune.variants' in their order, else every variant.
  std::vector<std::pair<ParamAt, std::vector<std::string>>> to_check;  // (parameter, its variants)
  std::vector<std::string> tuned;
  auto add_study = [&](const Variant& v, const std::vector<ParamAt>* variant_space) {
    TuneStudy study{v.name, v.overrides, {}};
    for (const auto& p : common) study.space.push_back(p.param);
    for (const auto& p : variant_space ? *variant_space : std::vector<ParamAt>{}) {
      auto same = std::find_if(study.space.begin(), study.space.end(),
                               [&](const TuneParam& q) { return q.key == p.param.key; });
      if (same != study.space.end()) {
        *same = p.param;  // the variant's own range wins
      } else {
        study.space.push_back(p.param);
      }
      to_check.push_back({p, {v.name}});
    }
    if (study.space.empty())
      t.report(variant_space ? "variants" : "space",
               "variant '" + v.name + "' has an empty search space");
    tuned.push_back(v.name);
    spec.studies.push_back(std::move(study));
  };
  if (experiment_ok) {
    for (const auto& [name, space] : own) {
      const auto v = std::find_if(spec.experiment.variants.begin(), spec.experiment.variants.end(),
                                  [&](const Variant& x) { return x.name == name; });
      if (v != spec.experiment.variants.end()) add_study(*v, &space);
    }
    if (own.empty()) {
      for (const auto& v : spec.experiment.variants) add_study(v, nullptr);
    }
    for (const auto& p : common) to_check.push_back({p, tuned});
    check_against_run_configs(path, spec, to_check);
  }
  for (const auto& issue : diag.issues()) {
    if (std::none_of(issues.begin(), issues.end(), [&](const config::Issue& x) {
          return x.path == issue.path && x.message == issue.message;
        })) {
      issues.push_back(issue);
    }
  }
  if (!issues.empty()) throw config::ConfigError(path, issues);
  return spec;
}

std::vector<std::string> tune_trial_overrides(const TuneSpec& spec, const TuneStudy& study,
                                              const std::vector<std::string>& params) {
  std::vector<std::string> out = spec.experiment.command_overrides;
  out.insert(out.end(), study.overrides.begin(), study.overrides.end());
  out.push_back("train.val_metric=" + spec.metric);
  out.insert(out.end(), params.begin(), params.end());
  return out;
}

RunConfig tune_trial_config(const TuneSpec& spec, const TuneStudy& study,
                            const std::vector<std::string>& params, const std::string& name) {
  auto doc = load_document(spec.experiment.source, spec.experiment.scale_overrides);
  for (const auto& o : tune_trial_overrides(spec, study, params)) doc.set(o);
  doc.set("train.seed=" + std::to_string(spec.seed));
  doc.set("name=" + name);
  return read_run_config(doc, {"experiment", "tune"});
}

}  // namespace aislib::train
