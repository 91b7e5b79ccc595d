#include <iostream>

#include "commands.h"

namespace ais {
void register_inspect(CLI::App& app) {
  auto* cmd =
      app.add_subcommand("inspect", "Print frames, fps, duration, controllers and D per clip");
  auto paths = std::make_shared<std::vector<std::string>>();
  cmd->add_option("paths", *paths, "Clip files, folders or globs")->required();
  cmd->callback([paths] { std::cout << "inspect: not built yet\n"; });
}
}  // namespace ais
