# Shared defaults of the experiments in this folder (included with `defaults: base.yaml`).
# Show the resolved config of a run: ais config show experiments/base.yaml train.steps=100
data:
  source: generated          # the production-style generator (data/synthetic)
  generator: {hours: 0.25, pose_dim: 64, seed: 1, style: studio}
  window: 64                 # training windows (paper: 224)
  eval_window: 64
  eval_stride: 64
  test_fraction: 0.05        # the paper's 95% / 5% split by clip
  val_fraction: 0.05
  split_seed: 0
model:
  encoder:
    name: bilstm
    bilstm: {layers: 2, hidden: 64}
  head:
    name: ais
    mlp: {depth: 2, width: 64, activation: leaky_relu}
  enforce_keyposes: true
schedule: {name: dba, augmentation: 2}
train:
  steps: 1500
  batch_size: 16
  optim: {optimizer: adam, lr: 0.002, warmup_steps: 100, lr_schedule: cosine, grad_clip: 1.0}
  loss: uncertainty
  loss_frames: all
  val_every: 250
  log_every: 50
  seed: 0
  workers: 1
  prefetch: 4
eval:
  sets: [algo, rand, prod]
  rand_ratio: 0.9
  seed: 1234
