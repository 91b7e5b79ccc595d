# Δ-Interpolator (Oreshkin et al. 2022) at the original sizes: width 1024, 6 blocks, 8 heads,
# 3-layer residual MLPs, dropout 0.2, 32-wide frame-index and gap-length tables of 256 rows; Adam
# at 2e-4 after a 50-step warm-up, then x0.1 steps; the paper's data protocol (224-frame windows,
# D = 596, 8.5 h of generated data).
#   ais train --config experiments/model_delta_paper.yaml --run-dir runs/delta_paper
#   ais model summary --config experiments/model_delta_paper.yaml
defaults: base.yaml
data:
  generator: {hours: 8.5, pose_dim: 596}
  window: 224
  eval_window: 224
  eval_stride: 224
model:
  rig: {rotations: 96, translations: 6, scalars: 2}   # D = 596, for `ais model summary` only
  encoder:
    name: delta_interpolator
    delta_interpolator: {width: 1024, blocks: 6, heads: 8, mlp_layers: 3, dropout: 0.2,
                         embedding_dim: 32, table_size: 256}
  head:
    name: slerp_offset
    mlp: {depth: 1}
  enforce_keyposes: true
schedule: {name: uniform, interval: 5, augmentation: 0}
train:
  steps: 100000
  batch_size: 64
  val_every: 2000
  workers: 4
  optim: {optimizer: adam, lr: 0.0002, warmup_steps: 50, lr_schedule: step, step_every: 50000,
          step_gamma: 0.1, grad_clip: 1.0}
