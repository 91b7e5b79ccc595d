#include "commands.h"

#include <limits.h>
#include <unistd.h>

#include "self_path.h"

namespace ais {
namespace {
std::string& stored_command_line() {
  static std::string line;
  return line;
}
std::string shell_quoted(const std::string& arg) {
  if (!arg.empty() && arg.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_-./=:,@+%") ==
                          std::string::npos) {
    return arg;
  }
  std::string out = "'";
  for (char c : arg) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}
}  // namespace

void set_command_line(int argc, char** argv) {
  std::string line = "ais";
  for (int i = 1; i < argc; ++i) line += " " + shell_quoted(argv[i]);
  stored_command_line() = line;
}

const std::string& command_line() { return stored_command_line(); }

std::string self_path() {
  char buf[PATH_MAX];
  const ssize_t n = ::readlink("/proc/self/exe", buf, sizeof(buf) - 1);
  if (n <= 0) return "";
  buf[n] = 0;
  return buf;
}

// Declared here rather than in commands.h: cmd_tune.cpp came later, and every cmd_*.cpp includes
// commands.h (each a ~40 s torch compile on 2 cores).
void register_tune(CLI::App& app);

void register_commands(CLI::App& app) {
  register_inspect(app);
  register_schedule(app);
  register_generate(app);
  register_model(app);
  register_train(app);
  register_eval(app);
  register_infer(app);
  register_plot(app);
  register_tune(app);
}
}  // namespace ais
