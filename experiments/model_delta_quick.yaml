# Δ-Interpolator (Oreshkin et al. 2022) at quick scale: trains in a few minutes on 2 cores on the
# generated production-style data, with its original schedule (a keypose every 5 frames).
#   ais train --config experiments/model_delta_quick.yaml --run-dir runs/delta_quick
#   ais model summary --config experiments/model_delta_quick.yaml
# docs/baselines.md lists what follows the original and what differs.
defaults: base.yaml
model:
  rig: {rotations: 8, translations: 4, scalars: 4}   # D = 64, for `ais model summary` only
  encoder:
    name: delta_interpolator
    delta_interpolator: {width: 64, blocks: 2, heads: 4, mlp_layers: 3, dropout: 0.1,
                         embedding_dim: 16, table_size: 64}
  head:
    name: slerp_offset   # the delta is added to SLERP (rotations) / LERP (the rest)
    mlp: {depth: 1}      # one linear output map, as the original's output heads
  enforce_keyposes: true
schedule: {name: uniform, interval: 5, augmentation: 0}
train:
  steps: 1000
  optim: {optimizer: adam, lr: 0.001, warmup_steps: 50, lr_schedule: cosine, grad_clip: 1.0}
