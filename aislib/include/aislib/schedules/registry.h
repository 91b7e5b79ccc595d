#pragma once
// Schedules by name. The registry is filled once, explicitly, by register_builtin_schedules()
// (under std::call_once); names are case-insensitive, a duplicate name throws, and an unknown
// name fails with the list of known ones.

#include <functional>
#include <string>
#include <vector>

#include "aislib/schedules/augmentation.h"
#include "aislib/schedules/dba.h"
#include "aislib/schedules/random_gap.h"
#include "aislib/schedules/schedule.h"
#include "aislib/schedules/transition.h"

namespace aislib::schedules {

/// Plain options of every built-in schedule; only the fields of the named schedule are used.
/// (YAML maps onto these fields one to one.)
struct ScheduleOptions {
  std::string name = "dba";  ///< dba | random | random_gap | uniform | lafan1 | transition | production
  DbaOptions dba;            ///< dba
  /// 0 = none; 1, 2, 3 = the paper's augmentation levels, applied on top of the named schedule.
  int augmentation = 0;
  double ratio = 0.9;           ///< random, random_gap: masked-frame ratio r in [0, 1)
  int64_t interval = 5;         ///< uniform: k >= 1
  int64_t lafan1_gap = -1;      ///< lafan1: transition length n (-1: fill the sequence)
  int64_t lafan1_context = 10;  ///< lafan1: past context frames C
  TransitionOptions transition;  ///< transition: context, sampled gap, target, no future
  RandomGapOptions random_gap;   ///< random_gap: share, length and weighting of the long gap

  /// Throws core::Error (kConfig) listing every invalid field at once.
  void validate() const;
  std::string to_string() const;
};

using ScheduleFactory = std::function<SchedulePtr(const ScheduleOptions&)>;

class ScheduleRegistry {
 public:
  /// The process-wide registry, with the built-ins registered.
  static ScheduleRegistry& instance();
  /// Throws std::invalid_argument on a duplicate (case-insensitive) name.
  void add(const std::string& name, const std::string& description, ScheduleFactory factory);
  /// Validates the options, builds the schedule, wraps it in AugmentedSchedule when
  /// options.augmentation > 0. Unknown name: core::Error (kConfig) listing the known names.
  SchedulePtr create(const ScheduleOptions& options) const;
  bool contains(const std::string& name) const;
  std::vector<std::string> names() const;  ///< sorted
  std::string description(const std::string& name) const;

 private:
  ScheduleRegistry() = default;
  struct Entry {
    std::string name;
    std::string description;
    ScheduleFactory factory;
  };
  const Entry& find(const std::string& name) const;
  std::vector<Entry> entries_;
};

/// Registers dba, random, random_gap, uniform, lafan1, transition and production (called once by instance()).
void register_builtin_schedules(ScheduleRegistry& registry);

/// ScheduleRegistry::instance().create(options).
SchedulePtr make_schedule(const ScheduleOptions& options);
std::vector<std::string> schedule_names();

}  // namespace aislib::schedules
