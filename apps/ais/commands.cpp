#include "commands.h"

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

void register_commands(CLI::App& app) {
  register_inspect(app);
  register_schedule(app);
  register_generate(app);
  register_model(app);
  register_train(app);
  register_eval(app);
  register_infer(app);
  register_plot(app);
}
}  // namespace ais
