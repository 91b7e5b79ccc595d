# CondMDI (Cohan et al. 2024, no text) at the original sizes: 1-D U-Net of width 512 with channel
# multipliers 2, 2, 2, 2 and group norm, T = 1000 cosine steps, x0 prediction, classifier-free
# guidance (p = 0.1), full 1000-step DDPM sampling; the paper's data protocol (224-frame windows,
# D = 596, 8.5 h of generated data).
#   ais train --config experiments/model_condmdi_paper.yaml --run-dir runs/condmdi_paper
#   ais model summary --config experiments/model_condmdi_paper.yaml
defaults: base.yaml
data:
  generator: {hours: 8.5, pose_dim: 596}
  window: 224
  eval_window: 224
  eval_stride: 224
model:
  rig: {rotations: 96, translations: 6, scalars: 2}   # D = 596, for `ais model summary` only
  encoder:
    name: identity
  head:
    name: condmdi
    condmdi: {width: 512, multipliers: [2, 2, 2, 2], groups: 32, dropout: 0.1,
              diffusion_steps: 1000, sampler: ddpm, sample_steps: 1000, guidance: 2.5,
              uncond_prob: 0.1, seed: 0}
  enforce_keyposes: true
schedule: {name: random, ratio: 0.9, augmentation: 0}
train:
  steps: 100000
  batch_size: 64
  val_every: 5000
  workers: 4
  optim: {optimizer: adamw, lr: 0.0001, warmup_steps: 1000, lr_schedule: cosine, grad_clip: 1.0}
