#include "infer_input.h"

#include "aislib/zoo/zoo.h"

namespace ais {

void add_infer_input_options(CLI::App* cmd, InferInputArgs& args) {
  cmd->add_option("--model", args.model, "checkpoint (best.ckpt of a run) or zoo:NAME")->required();
  cmd->add_option("--input", args.input,
                  "a .bvh, a .keys.json, or a generated dataset folder (synthetic.json)")
      ->required();
  cmd->add_option("--clip", args.options.clip,
                  "generated dataset: the clip's name (default: the first)");
  cmd->add_option("--keys", args.keys, "keypose frames, e.g. 0,12,20");
  cmd->add_option("--keys-from", args.options.keys_from,
                  "dba | production | FILE of frame numbers (default: production keys of curves)");
  cmd->add_option("--window", args.window,
                  "frames per model window (default: the training window of the checkpoint's run; "
                  "0: whole span)");
  // Curves: an action keys some of the rig's controllers, so the rest take rest values by default
  // (as in the Blender add-on); --strict-rig refuses such a file instead.
  args.options.allow_missing = true;
  cmd->add_flag("--allow-missing", args.options.allow_missing,
                "curves: rig controllers the file does not animate take rest values (the default)");
  cmd->add_flag("--strict-rig{false}", args.options.allow_missing,
                "curves: refuse a file that does not animate every controller of the rig");
}

aislib::infer::Inbetweener load_model(const InferInputArgs& args) {
  // zoo:NAME -> its verified file, once; the window comes from the run config stored beside it.
  const auto path = aislib::zoo::resolve(args.model);
  aislib::infer::Inbetweener model(path);
  model.set_window(args.window >= 0 ? args.window : aislib::infer::run_training_window(path));
  return model;
}

aislib::infer::Input load_infer_input(const InferInputArgs& args,
                                      const aislib::infer::Inbetweener& model) {
  auto options = args.options;
  if (!args.keys.empty()) options.keys = aislib::infer::parse_key_list(args.keys);
  return aislib::infer::load_input(args.input, model, options);
}

}  // namespace ais
