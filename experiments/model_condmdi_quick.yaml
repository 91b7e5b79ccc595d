# CondMDI (Cohan et al. 2024, no text) at quick scale: a small 1-D U-Net denoiser over the whole
# window, x0 prediction, cosine schedule with T = 1000, keyposes dropped with p = 0.1 for
# classifier-free guidance, random training masks; sampled with 20 DDIM steps.
#   ais train --config experiments/model_condmdi_quick.yaml --run-dir runs/condmdi_quick
#   ais model summary --config experiments/model_condmdi_quick.yaml
# Full DDPM sampling: --set model.head.condmdi.sampler=ddpm --set model.head.condmdi.sample_steps=1000
defaults: base.yaml
model:
  rig: {rotations: 8, translations: 4, scalars: 4}   # D = 64, for `ais model summary` only
  encoder:
    name: identity     # h = S0 = masked keyposes ++ mask: the denoiser's conditioning
  head:
    name: condmdi
    condmdi: {width: 32, multipliers: [1, 2, 2], groups: 8, dropout: 0.1, diffusion_steps: 1000,
              sampler: ddim, sample_steps: 20, guidance: 2.5, uncond_prob: 0.1, seed: 0}
  enforce_keyposes: true
schedule: {name: random, ratio: 0.9, augmentation: 0}
train:
  steps: 1000
  optim: {optimizer: adam, lr: 0.001, warmup_steps: 100, lr_schedule: cosine, grad_clip: 1.0}
