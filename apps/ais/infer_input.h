#pragma once
// The input options shared by `ais infer` and `ais plot`.
#include <CLI/CLI.hpp>
#include <memory>
#include <string>

#include "aislib/infer/input.h"

namespace ais {

struct InferInputArgs {
  std::string model;
  std::string input;
  std::string keys;
  int64_t window = -1;  ///< -1: the run's training window (run_training_window), 0: whole span
  aislib::infer::InputOptions options;
};

void add_infer_input_options(CLI::App* cmd, InferInputArgs& args);
/// load_input with the parsed --keys.
aislib::infer::Input load_infer_input(const InferInputArgs& args,
                                      const aislib::infer::Inbetweener& model);
/// The checkpoint, with the model window of --window.
aislib::infer::Inbetweener load_model(const InferInputArgs& args);
using aislib::infer::parse_fix;

}  // namespace ais
