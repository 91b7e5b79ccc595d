#pragma once
#include <CLI/CLI.hpp>
#include <string>

namespace ais {
/// Adds every subcommand to the app; each subcommand lives in its own cmd_<name>.cpp.
void register_commands(CLI::App& app);
void register_inspect(CLI::App& app);
void register_schedule(CLI::App& app);
void register_generate(CLI::App& app);
void register_model(CLI::App& app);
void register_train(CLI::App& app);
void register_eval(CLI::App& app);
void register_infer(CLI::App& app);
void register_plot(CLI::App& app);
/// The command line this process was started with ("ais run x.yaml scale=medium"), arguments
/// quoted where a shell would need it; recorded beside results (provenance).
void set_command_line(int argc, char** argv);
const std::string& command_line();
}  // namespace ais
