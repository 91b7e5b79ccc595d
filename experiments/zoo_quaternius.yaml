# A shipped zoo model (docs/models.md, "Model zoo"; scripts/train_zoo.sh trains it): AIS-BiLSTM on
# every action of one hand-keyed Quaternius character (CC0). The recipe is quaternius_blender.yaml's
# `blender_group` row: the head starts at Blender's own AUTO_CLAMPED Bezier in-betweening
# (spline_blender) and learns a gated residual, trained on the animator's own keys. Every action
# is trained on, so there is no held-out action inside the character: validation runs on the
# training clips, and the index scores the model on the other character (same rig, nearly the
# same actions: an optimistic figure; quaternius_blender.yaml's leave-one-action-out folds are the
# unseen-action estimate).
#   ais train --config experiments/zoo_quaternius.yaml --run-dir runs/zoo/quaternius_male
#   ais train --config experiments/zoo_quaternius.yaml \
#     'data.paths=[../../shared/data/quaternius/Female_Casual]' --run-dir runs/zoo/quaternius_female
defaults: base.yaml
data:
  source: files
  paths: [../../shared/data/quaternius/Male_Casual]
  test_fraction: 0
  val_fraction: 0
  window: 24
  eval_window: 48
  eval_stride: 48
model:
  head:
    name: ais
    interpolation_prior: true
    interpolation: spline_blender
    synthesis: residual
    mlp: {depth: 1}
schedule: {name: production, augmentation: 0}
train:
  steps: 3200
  batch_size: 8
  loss: l1
  loss_frames: non_keyposes
  loss_reduction: sequences
  val_every: 400
  val_at_start: true
  threads: 1
