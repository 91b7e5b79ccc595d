#include "aislib/core/provenance.h"

#include <fmt/format.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <thread>
#include <utility>

namespace aislib::core {
namespace {

std::string first_line_of(const std::string& command) {
  std::string out;
  if (FILE* p = ::popen(command.c_str(), "r")) {
    char buf[256];
    if (std::fgets(buf, sizeof(buf), p)) out = buf;
    ::pclose(p);
  }
  while (!out.empty() && (out.back() == '\n' || out.back() == '\r')) out.pop_back();
  return out;
}

}  // namespace

std::string source_root() { return AISLIB_SOURCE_ROOT; }

std::string git_revision() {
  const std::string git = "git -C '" + source_root() + "' ";
  std::string rev = first_line_of(git + "rev-parse HEAD 2>/dev/null");
  if (rev.empty()) return "unknown";
  if (!first_line_of(git + "status --porcelain -uno 2>/dev/null").empty()) rev += "-dirty";
  return rev;
}

std::string utc_now() {
  const std::time_t now = std::time(nullptr);
  std::tm tm{};
  ::gmtime_r(&now, &tm);
  char buf[32];
  std::strftime(buf, sizeof(buf), "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

MachineInfo machine_info() {
  MachineInfo m;
  m.cores = std::thread::hardware_concurrency();
  char host[256] = {0};
  ::gethostname(host, sizeof(host) - 1);
  m.host = host;
  std::ifstream cpuinfo("/proc/cpuinfo");
  for (std::string line; std::getline(cpuinfo, line);) {
    if (line.rfind("model name", 0) == 0) {
      const auto colon = line.find(':');
      if (colon != std::string::npos) m.cpu = line.substr(line.find_first_not_of(' ', colon + 1));
      break;
    }
  }
  double load[1];
  if (::getloadavg(load, 1) == 1) m.load1 = load[0];
  return m;
}

std::string describe(const MachineInfo& m) {
  std::string out = fmt::format("{} cores", m.cores);
  if (!m.cpu.empty()) out += " (" + m.cpu + ")";
  if (!m.host.empty()) out += ", host " + m.host;
  if (m.load1 >= 0) out += fmt::format(", load {:.2f}", m.load1);
  return out;
}

std::string format_duration(double seconds) {
  if (seconds < 60) return fmt::format("{:.1f} s", seconds);
  const auto total = static_cast<int64_t>(std::llround(seconds));
  const int64_t h = total / 3600, min = (total % 3600) / 60, s = total % 60;
  if (h > 0) return fmt::format("{} h {:02d} min {:02d} s", h, min, s);
  return fmt::format("{} min {:02d} s", min, s);
}

Provenance start_provenance(std::string command) {
  Provenance p;
  p.command = std::move(command);
  p.revision = git_revision();
  p.started = utc_now();
  p.machine_start = describe(machine_info());
  return p;
}

std::string provenance_lines(const Provenance& p, const std::string& prefix) {
  if (p.revision.empty()) return "";
  std::string out;
  out += prefix + "written by: `" + (p.command.empty() ? std::string("ais") : p.command) + "`\n";
  out += prefix + "revision: " + p.revision + "\n";
  out += prefix + "started: " + p.started + "\n";
  out += prefix + "wall time: " + format_duration(p.wall_seconds) + "\n";
  out += prefix + "machine: " + p.machine_start + " at the start" +
         (p.load_end >= 0 ? fmt::format(", {:.2f} at the end", p.load_end) : std::string()) + "\n";
  if (!p.runs.empty()) out += prefix + "runs: " + p.runs + "\n";
  return out;
}

}  // namespace aislib::core
