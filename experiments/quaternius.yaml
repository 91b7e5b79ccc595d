# In-betweening from the animator's own keys on the hand-keyed Quaternius curves
# (../shared/data/quaternius, 2 characters x 12 actions at 24 fps, D = 312). Leave-one-action-out:
# the Walk clips of both characters are held out; Prod uses the animator's key frames.
#   ais run experiments/quaternius.yaml scale=quick
#   ais run experiments/quaternius.yaml scale=medium --jobs 2   # 3 seeds
#   ais run experiments/quaternius.yaml data.test_pattern=Punch     # another held-out action
defaults: base.yaml
experiment:
  name: quaternius
  seeds: [0]
  scale: quick
  scales:
    quick: [train.steps=800]
    # 3 seeds, trained 4x longer; one torch thread per run for --jobs 2.
    medium: ["experiment.seeds=[0,1,2]", train.steps=3200, train.val_every=400, train.threads=1]
    paper: [train.steps=20000, model.encoder.bilstm.hidden=256, model.head.mlp.width=256]
  variants:
    ais_bilstm: [model.head.name=ais]
    direct_bilstm: [model.head.name=direct]
  baselines: [slerp, spline]
data:
  source: files
  paths: [../../shared/data/quaternius]
  test_pattern: Walk
  window: 24
  eval_window: 48
  eval_stride: 48
train:
  batch_size: 8
  val_every: 200
