# Leave-one-action-out on the Quaternius curves with Blender's own in-betweening rule (issue 18):
# the keys are 91 % AUTO_CLAMPED Bezier (results/quaternius_handles.md), so the classical
# baseline that matches how the curves were drawn is `spline_blender`, and the learned row
# `blender_group` is quaternius_loao's spline_group with its interpolation path on that rule
# (model.head.interpolation: spline_blender): it starts at spline_blender and keeps it unless
# training beats it on unseen validation actions. Same data, folds, steps and seeds as
# quaternius_loao.yaml.
#   ais run experiments/quaternius_blender.yaml 'experiment.seeds=[0,1,2]' train.threads=1 --jobs 2
defaults: base.yaml
experiment:
  name: quaternius_blender
  seeds: [0]
  scale: quick
  scales:
    quick: [train.steps=800]
    medium: ["experiment.seeds=[0,1,2]", train.steps=3200, train.val_every=400, train.threads=1]
  baselines: [slerp, spline, spline_blender]
  variants:
    blender_group@Clapping: [model.head.name=ais, model.head.interpolation_prior=true, model.head.interpolation=spline_blender, model.head.mlp.depth=1, model.head.synthesis=residual, train.loss=l1, train.loss_frames=non_keyposes, train.loss_reduction=sequences, schedule.name=production, schedule.augmentation=0, train.val_at_start=true, data.val_fraction=0.25, 'data.val_group=_([A-Za-z]+)$', data.test_pattern=_Clapping$]
    blender_group@Death: [model.head.name=ais, model.head.interpolation_prior=true, model.head.interpolation=spline_blender, model.head.mlp.depth=1, model.head.synthesis=residual, train.loss=l1, train.loss_frames=non_keyposes, train.loss_reduction=sequences, schedule.name=production, schedule.augmentation=0, train.val_at_start=true, data.val_fraction=0.25, 'data.val_group=_([A-Za-z]+)$', data.test_pattern=_Death$]
    blender_group@Idle: [model.head.name=ais, model.head.interpolation_prior=true, model.head.interpolation=spline_blender, model.head.mlp.depth=1, model.head.synthesis=residual, train.loss=l1, train.loss_frames=non_keyposes, train.loss_reduction=sequences, schedule.name=production, schedule.augmentation=0, train.val_at_start=true, data.val_fraction=0.25, 'data.val_group=_([A-Za-z]+)$', data.test_pattern=_Idle$]
    blender_group@Jump: [model.head.name=ais, model.head.interpolation_prior=true, model.head.interpolation=spline_blender, model.head.mlp.depth=1, model.head.synthesis=residual, train.loss=l1, train.loss_frames=non_keyposes, train.loss_reduction=sequences, schedule.name=production, schedule.augmentation=0, train.val_at_start=true, data.val_fraction=0.25, 'data.val_group=_([A-Za-z]+)$', data.test_pattern=_Jump$]
    blender_group@Punch: [model.head.name=ais, model.head.interpolation_prior=true, model.head.interpolation=spline_blender, model.head.mlp.depth=1, model.head.synthesis=residual, train.loss=l1, train.loss_frames=non_keyposes, train.loss_reduction=sequences, schedule.name=production, schedule.augmentation=0, train.val_at_start=true, data.val_fraction=0.25, 'data.val_group=_([A-Za-z]+)$', data.test_pattern=_Punch$]
    blender_group@Roll: [model.head.name=ais, model.head.interpolation_prior=true, model.head.interpolation=spline_blender, model.head.mlp.depth=1, model.head.synthesis=residual, train.loss=l1, train.loss_frames=non_keyposes, train.loss_reduction=sequences, schedule.name=production, schedule.augmentation=0, train.val_at_start=true, data.val_fraction=0.25, 'data.val_group=_([A-Za-z]+)$', data.test_pattern=_Roll$]
    blender_group@Run: [model.head.name=ais, model.head.interpolation_prior=true, model.head.interpolation=spline_blender, model.head.mlp.depth=1, model.head.synthesis=residual, train.loss=l1, train.loss_frames=non_keyposes, train.loss_reduction=sequences, schedule.name=production, schedule.augmentation=0, train.val_at_start=true, data.val_fraction=0.25, 'data.val_group=_([A-Za-z]+)$', data.test_pattern=_Run$]
    blender_group@RunningJump: [model.head.name=ais, model.head.interpolation_prior=true, model.head.interpolation=spline_blender, model.head.mlp.depth=1, model.head.synthesis=residual, train.loss=l1, train.loss_frames=non_keyposes, train.loss_reduction=sequences, schedule.name=production, schedule.augmentation=0, train.val_at_start=true, data.val_fraction=0.25, 'data.val_group=_([A-Za-z]+)$', data.test_pattern=_RunningJump$]
    blender_group@Sitting: [model.head.name=ais, model.head.interpolation_prior=true, model.head.interpolation=spline_blender, model.head.mlp.depth=1, model.head.synthesis=residual, train.loss=l1, train.loss_frames=non_keyposes, train.loss_reduction=sequences, schedule.name=production, schedule.augmentation=0, train.val_at_start=true, data.val_fraction=0.25, 'data.val_group=_([A-Za-z]+)$', data.test_pattern=_Sitting$]
    blender_group@Standing: [model.head.name=ais, model.head.interpolation_prior=true, model.head.interpolation=spline_blender, model.head.mlp.depth=1, model.head.synthesis=residual, train.loss=l1, train.loss_frames=non_keyposes, train.loss_reduction=sequences, schedule.name=production, schedule.augmentation=0, train.val_at_start=true, data.val_fraction=0.25, 'data.val_group=_([A-Za-z]+)$', data.test_pattern=_Standing$]
    blender_group@SwordSlash: [model.head.name=ais, model.head.interpolation_prior=true, model.head.interpolation=spline_blender, model.head.mlp.depth=1, model.head.synthesis=residual, train.loss=l1, train.loss_frames=non_keyposes, train.loss_reduction=sequences, schedule.name=production, schedule.augmentation=0, train.val_at_start=true, data.val_fraction=0.25, 'data.val_group=_([A-Za-z]+)$', data.test_pattern=_SwordSlash$]
    blender_group@Walk: [model.head.name=ais, model.head.interpolation_prior=true, model.head.interpolation=spline_blender, model.head.mlp.depth=1, model.head.synthesis=residual, train.loss=l1, train.loss_frames=non_keyposes, train.loss_reduction=sequences, schedule.name=production, schedule.augmentation=0, train.val_at_start=true, data.val_fraction=0.25, 'data.val_group=_([A-Za-z]+)$', data.test_pattern=_Walk$]
data:
  source: files
  paths: [../../shared/data/quaternius]
  window: 24
  eval_window: 48
  eval_stride: 48
train:
  batch_size: 8
  val_every: 200
