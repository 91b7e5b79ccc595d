// The generated production-style training data of a run config (data.source = generated).
#include "aislib/data/synthetic.h"
#include "aislib/train/config.h"
#include "aislib/train/pipeline.h"

namespace aislib::train {

std::vector<rig::Clip> generate_training_clips(const DataConfig& config) {
  data::SyntheticOptions options;
  options.pose_dim = static_cast<int>(config.pose_dim);
  options.character_seed = config.generator_seed;
  options.style = data::SyntheticStyle::preset(config.style);
  data::SyntheticCharacter character(options);
  auto generated = character.generate(config.hours, config.generator_seed);
  std::vector<rig::Clip> clips;
  clips.reserve(generated.size());
  for (auto& g : generated) clips.push_back(std::move(g.clip));
  return clips;
}

}  // namespace aislib::train
