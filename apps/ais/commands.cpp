#include "commands.h"

namespace ais {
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
