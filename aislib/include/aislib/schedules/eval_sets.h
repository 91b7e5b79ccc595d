#pragma once
// The paper's evaluation sets, built from a held-out split (paper, "Datasets and Evaluation
// Setup"): Algo (held-out + DBA), Rand (held-out + random r = 0.9 with a fixed seed) and Prod
// (held-out + production keys: the generator's block keys, or the animator's keys of curve files).

#include <string>
#include <vector>

#include "aislib/schedules/dba.h"
#include "aislib/schedules/schedule.h"

namespace aislib::rig {
class Normalizer;
}

namespace aislib::schedules {

/// What DBA measures speed on for a clip. Skeleton clips (BVH): joint positions [N, 3J] as
/// features. Rigs: the pose made root-relative and, when a normaliser is given, normalised (the
/// paper's pose space); without one the raw pose is used. input.clip points at `clip`.
ScheduleInput schedule_input(const rig::Clip& clip, const rig::Normalizer* normalizer = nullptr);

enum class EvalSetKind { kAlgo, kRand, kProd };
const char* to_string(EvalSetKind kind);  ///< "algo", "rand", "prod"
/// Parses "algo|rand|prod" (case-insensitive); core::Error (kConfig) listing them otherwise.
EvalSetKind parse_eval_set_kind(const std::string& name);

struct EvalSetOptions {
  DbaOptions dba;          ///< Algo
  double ratio = 0.9;      ///< Rand: masked-frame ratio
  uint64_t seed = 0x5eed;  ///< Rand: clip c draws from derive_seed(seed, FNV-1a of its name)
};

struct EvalSet {
  EvalSetKind kind = EvalSetKind::kAlgo;
  std::string schedule;                    ///< describe() of the schedule used
  std::vector<int> clips;                  ///< indices into the clip list (the held-out split)
  std::vector<std::vector<int64_t>> keys;  ///< per entry of `clips`
};

/// A keyframe set's schedule: DBA with options.dba (Algo), random at options.ratio (Rand), the
/// production keys (Prod). Shared by make_eval_set and the trainer's keyframe_sets validation.
SchedulePtr eval_set_schedule(EvalSetKind kind, const EvalSetOptions& options = {});

/// The keyposes of every held-out clip under the set's schedule. Deterministic: the same clips
/// and options give the same set whatever the order of `held_out`. Prod throws DataError naming
/// the first clip without production keys.
EvalSet make_eval_set(EvalSetKind kind, const std::vector<rig::Clip>& clips,
                      const std::vector<int>& held_out, const rig::Normalizer* normalizer = nullptr,
                      const EvalSetOptions& options = {});

}  // namespace aislib::schedules
