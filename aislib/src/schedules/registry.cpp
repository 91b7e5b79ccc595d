#include "aislib/schedules/registry.h"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <mutex>
#include <stdexcept>

#include "aislib/core/error.h"
#include "aislib/schedules/lafan1.h"
#include "aislib/schedules/production.h"
#include "aislib/schedules/random.h"
#include "aislib/schedules/uniform.h"

namespace aislib::schedules {

namespace {
std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}
}  // namespace

void ScheduleOptions::validate() const {
  std::vector<std::string> errors;
  if (!ScheduleRegistry::instance().contains(name)) {
    errors.push_back(fmt::format("unknown schedule '{}' (known: {})", name,
                                 fmt::join(ScheduleRegistry::instance().names(), ", ")));
  }
  // Every field is checked whatever the name (the defaults are valid), so no schedule-specific
  // branching is needed here; the schedules' constructors check their own fields again.
  dba.validate(errors);
  if (augmentation < 0 || augmentation > 3) {
    errors.push_back(fmt::format("augmentation must be 0..3 (got {})", augmentation));
  }
  if (!(ratio >= 0 && ratio < 1))
    errors.push_back(fmt::format("ratio must be in [0, 1) (got {})", ratio));
  if (interval < 1) errors.push_back(fmt::format("interval must be >= 1 (got {})", interval));
  if (lafan1_context < 1) {
    errors.push_back(fmt::format("lafan1_context must be >= 1 (got {})", lafan1_context));
  }
  if (lafan1_gap == 0 || lafan1_gap < -1) {
    errors.push_back(fmt::format("lafan1_gap must be >= 1 or -1 (got {})", lafan1_gap));
  }
  if (transition.context < 1)
    errors.push_back(fmt::format("transition.context must be >= 1 (got {})", transition.context));
  check_gap_range("transition", transition.min_gap, transition.max_gap, transition.weighting,
                  errors);
  check_random_gap_options(random_gap, errors);
  if (!errors.empty()) {
    throw core::Error(core::ErrorClass::kConfig,
                      fmt::format("invalid schedule options: {}", fmt::join(errors, "; ")));
  }
}

std::string ScheduleOptions::to_string() const {
  return fmt::format(
      "name={} augmentation={} ratio={} interval={} lafan1_gap={} lafan1_context={} "
      "transition=(context={} min_gap={} max_gap={} weighting={}) "
      "random_gap=(probability={} min_gap={} max_gap={} weighting={} dense_context={} truncate={}) "
      "dba=({})",
      name, augmentation, ratio, interval, lafan1_gap, lafan1_context, transition.context,
      transition.min_gap, transition.max_gap, transition.weighting, random_gap.probability,
      random_gap.min_gap, random_gap.max_gap, random_gap.weighting, random_gap.dense_context,
      random_gap.truncate, dba.to_string());
}

ScheduleRegistry& ScheduleRegistry::instance() {
  static ScheduleRegistry registry;
  static std::once_flag once;
  std::call_once(once, [] { register_builtin_schedules(registry); });
  return registry;
}

void ScheduleRegistry::add(const std::string& name, const std::string& description,
                           ScheduleFactory factory) {
  if (contains(name)) throw std::invalid_argument("schedule '" + name + "' is already registered");
  entries_.push_back({lower(name), description, std::move(factory)});
}

bool ScheduleRegistry::contains(const std::string& name) const {
  const std::string key = lower(name);
  return std::any_of(entries_.begin(), entries_.end(),
                     [&](const Entry& e) { return e.name == key; });
}

const ScheduleRegistry::Entry& ScheduleRegistry::find(const std::string& name) const {
  const std::string key = lower(name);
  for (const auto& e : entries_) {
    if (e.name == key) return e;
  }
  throw core::Error(core::ErrorClass::kConfig, fmt::format("unknown schedule '{}' (known: {})",
                                                           name, fmt::join(names(), ", ")));
}

std::vector<std::string> ScheduleRegistry::names() const {
  std::vector<std::string> out;
  for (const auto& e : entries_) out.push_back(e.name);
  std::sort(out.begin(), out.end());
  return out;
}

std::string ScheduleRegistry::description(const std::string& name) const {
  return find(name).description;
}

SchedulePtr ScheduleRegistry::create(const ScheduleOptions& options) const {
  const Entry& entry = find(options.name);
  options.validate();
  SchedulePtr schedule = entry.factory(options);
  if (options.augmentation > 0 && schedule->truncates()) {
    // Augmentation edits keys over the whole sequence (and adds its last frame), which would undo
    // the truncation.
    throw core::Error(
        core::ErrorClass::kConfig,
        fmt::format("schedule '{}' ends the sequence at its last keypose: it takes no augmentation "
                    "(got augmentation {})",
                    schedule->name(), options.augmentation));
  }
  if (options.augmentation > 0) {
    schedule = std::make_shared<AugmentedSchedule>(
        schedule, AugmentationParams::level(options.augmentation), options.augmentation);
  }
  return schedule;
}

void register_builtin_schedules(ScheduleRegistry& registry) {
  registry.add("dba", "keyposes at persistent multi-scale minima of motion speed (Miura et al.)",
               [](const ScheduleOptions& o) { return std::make_shared<DbaSchedule>(o.dba); });
  registry.add("random", "K = round((1-r)N) keyposes at random frames (masked ratio r)",
               [](const ScheduleOptions& o) { return std::make_shared<RandomSchedule>(o.ratio); });
  registry.add("random_gap",
               "random keyposes (masked ratio r) and, in a share of the sequences, one long gap",
               [](const ScheduleOptions& o) {
                 return std::make_shared<RandomGapSchedule>(o.ratio, o.random_gap);
               });
  registry.add("uniform", "a keypose every k frames", [](const ScheduleOptions& o) {
    return std::make_shared<UniformSchedule>(o.interval);
  });
  registry.add("lafan1", "LaFAN1 protocol: context frames 0..C-1 and the target C+n onwards",
               [](const ScheduleOptions& o) {
                 return std::make_shared<Lafan1Schedule>(o.lafan1_gap, o.lafan1_context);
               });
  registry.add(
      "transition",
      "LaFAN1's training layout: context 0..C-1, a sampled gap n, the target C+n, no future",
      [](const ScheduleOptions& o) { return std::make_shared<TransitionSchedule>(o.transition); });
  registry.add("production", "the keyposes stored with the clip (animator's or block keys)",
               [](const ScheduleOptions&) { return std::make_shared<ProductionSchedule>(); });
}

SchedulePtr make_schedule(const ScheduleOptions& options) {
  return ScheduleRegistry::instance().create(options);
}

std::vector<std::string> schedule_names() { return ScheduleRegistry::instance().names(); }

}  // namespace aislib::schedules
