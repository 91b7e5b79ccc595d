#include "aislib/schedules/eval_sets.h"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>

#include "aislib/core/error.h"
#include "aislib/rig/clip.h"
#include "aislib/schedules/production.h"
#include "aislib/schedules/random.h"

namespace aislib::schedules {

ScheduleInput schedule_input(const rig::Clip& clip, const rig::Normalizer* normalizer) {
  ScheduleInput input;
  input.clip = &clip;
  input.pose = rig::make_root_relative(clip.pose, clip.schema, clip.root_controller);
  if (normalizer != nullptr && normalizer->defined())
    input.pose = normalizer->normalise(input.pose);
  if (clip.skeleton) {
    input.features = rig::joint_positions(clip).reshape({clip.num_frames(), -1});
  }
  return input;
}

const char* to_string(EvalSetKind kind) {
  switch (kind) {
    case EvalSetKind::kAlgo:
      return "algo";
    case EvalSetKind::kRand:
      return "rand";
    case EvalSetKind::kProd:
      return "prod";
  }
  return "?";
}

EvalSetKind parse_eval_set_kind(const std::string& name) {
  std::string lower = name;
  std::transform(lower.begin(), lower.end(), lower.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  for (auto kind : {EvalSetKind::kAlgo, EvalSetKind::kRand, EvalSetKind::kProd}) {
    if (lower == to_string(kind)) return kind;
  }
  throw core::Error(core::ErrorClass::kConfig,
                    fmt::format("unknown evaluation set '{}' (known: algo, rand, prod)", name));
}

namespace {
uint64_t fnv1a(const std::string& s) {
  uint64_t h = 1469598103934665603ULL;
  for (unsigned char c : s) {
    h ^= c;
    h *= 1099511628211ULL;
  }
  return h;
}
}  // namespace

SchedulePtr eval_set_schedule(EvalSetKind kind, const EvalSetOptions& options) {
  switch (kind) {
    case EvalSetKind::kAlgo:
      return std::make_shared<DbaSchedule>(options.dba);
    case EvalSetKind::kRand:
      return std::make_shared<RandomSchedule>(options.ratio);
    case EvalSetKind::kProd:
      break;
  }
  return std::make_shared<ProductionSchedule>();
}

EvalSet make_eval_set(EvalSetKind kind, const std::vector<rig::Clip>& clips,
                      const std::vector<int>& held_out, const rig::Normalizer* normalizer,
                      const EvalSetOptions& options) {
  EvalSet set;
  set.kind = kind;
  set.clips = held_out;
  const SchedulePtr schedule = eval_set_schedule(kind, options);
  set.schedule = schedule->describe();
  for (int index : held_out) {
    if (index < 0 || index >= static_cast<int>(clips.size())) {
      throw core::DataError(
          fmt::format("held-out clip index {} outside 0..{}", index, clips.size() - 1));
    }
    const rig::Clip& clip = clips[index];
    ScheduleInput input;
    if (kind == EvalSetKind::kAlgo) {
      input = schedule_input(clip, normalizer);
    } else {
      input.clip = &clip;
    }
    Rng rng(derive_seed(options.seed, fnv1a(clip.name)));
    set.keys.push_back(schedule->select(input, rng));
  }
  return set;
}

}  // namespace aislib::schedules
