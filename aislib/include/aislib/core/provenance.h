#pragma once
// Where a result comes from: the source revision, the machine and the time. Written beside every
// results file and run directory, so that a number can be traced to the code and the machine
// that produced it. Torch-free.

#include <string>

namespace aislib::core {

/// The source tree aislib was built from (its top folder, absolute).
std::string source_root();

/// The git revision of the source tree this aislib was built from: "<sha>", "<sha>-dirty" when
/// tracked files differ from it, "unknown" outside a git checkout.
std::string git_revision();

/// Now, UTC, ISO 8601 to the second ("2026-12-17T10:07:24Z").
std::string utc_now();

struct MachineInfo {
  unsigned cores = 0;    ///< hardware threads
  std::string cpu;       ///< the CPU's model name ("" when unknown)
  std::string host;
  double load1 = -1;     ///< 1-minute load average (-1 when unknown)
};

MachineInfo machine_info();

/// "2 cores (AMD EPYC ...), host h, load 1.23".
std::string describe(const MachineInfo& machine);

/// "1 h 02 min 03 s", "4 min 05 s", "12.3 s".
std::string format_duration(double seconds);

/// Where one results file comes from.
struct Provenance {
  std::string command;        ///< the command line that wrote it
  std::string revision;       ///< git revision, "-dirty" when the tree had changes
  std::string started;        ///< UTC, ISO 8601
  std::string machine_start;  ///< cores, CPU, host, load at the start (describe)
  double load_end = -1;       ///< 1-minute load average at the end
  double wall_seconds = 0;
  /// Where the numbers' runs were trained, when the job reuses earlier runs ("" when not
  /// applicable): see train::describe_run_origins.
  std::string runs;
};

/// A Provenance for a job starting now: revision, time and machine filled in.
Provenance start_provenance(std::string command);

/// The provenance as lines `prefix key: value` (a markdown list with "- ", CSV comments with
/// "# "): written by, revision, started, wall time, machine, and runs when set. Empty when no
/// revision is set.
std::string provenance_lines(const Provenance& p, const std::string& prefix);

}  // namespace aislib::core
