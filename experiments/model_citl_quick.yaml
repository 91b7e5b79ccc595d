# CITL (Mo et al. 2023) at quick scale: keyframe encoder, intermediate-token generator and decoder
# (RMSNorm, relative positions), direct output with the keyframes written back; trained with
# random keyframes (the first and last frames always in).
#   ais train --config experiments/model_citl_quick.yaml --run-dir runs/citl_quick
#   ais model summary --config experiments/model_citl_quick.yaml
defaults: base.yaml
model:
  rig: {rotations: 8, translations: 4, scalars: 4}   # D = 64, for `ais model summary` only
  encoder:
    name: citl
    citl: {width: 64, heads: 4, encoder_layers: 1, generator_layers: 1, decoder_layers: 1,
           feedforward: 128, dropout: 0.1, max_distance: 64}
  head:
    name: direct
    mlp: {depth: 1}
  enforce_keyposes: true   # the keyframes are hard constraints
  recentre: true           # translations relative to the mean keyframe root, as CITL
schedule: {name: random, ratio: 0.85, augmentation: 0}
train:
  steps: 1000
  optim: {optimizer: adam, lr: 0.001, warmup_steps: 100, lr_schedule: cosine, grad_clip: 1.0}
