# Leave-one-action-out on the hand-keyed Quaternius curves (issue 18): 12 folds, each holding out
# one action of both characters (data.test_pattern is a regular expression: `_Run$` holds out
# Female_Run and Man_Run, not RunningJump). Prod scores the animator's own keys. A row's figure is
# over its folds (variants ROW@ACTION); the classical baselines are scored on every fold's test set.
#   ais run experiments/quaternius_loao.yaml scale=quick --jobs 2    # 60 runs (5 rows x 12 folds)
#   ais run experiments/quaternius_loao.yaml scale=medium --jobs 2   # 5 rows x 12 folds x 3 seeds
defaults: base.yaml
experiment:
  name: quaternius_loao
  seeds: [0]
  scale: quick
  scales:
    quick: [train.steps=800]
    medium: ["experiment.seeds=[0,1,2]", train.steps=3200, train.val_every=400, train.threads=1]
  baselines: [slerp, spline]
  variants:
    ais_bilstm@Clapping: [model.head.name=ais, data.test_pattern=_Clapping$]
    ais_bilstm@Death: [model.head.name=ais, data.test_pattern=_Death$]
    ais_bilstm@Idle: [model.head.name=ais, data.test_pattern=_Idle$]
    ais_bilstm@Jump: [model.head.name=ais, data.test_pattern=_Jump$]
    ais_bilstm@Punch: [model.head.name=ais, data.test_pattern=_Punch$]
    ais_bilstm@Roll: [model.head.name=ais, data.test_pattern=_Roll$]
    ais_bilstm@Run: [model.head.name=ais, data.test_pattern=_Run$]
    ais_bilstm@RunningJump: [model.head.name=ais, data.test_pattern=_RunningJump$]
    ais_bilstm@Sitting: [model.head.name=ais, data.test_pattern=_Sitting$]
    ais_bilstm@Standing: [model.head.name=ais, data.test_pattern=_Standing$]
    ais_bilstm@SwordSlash: [model.head.name=ais, data.test_pattern=_SwordSlash$]
    ais_bilstm@Walk: [model.head.name=ais, data.test_pattern=_Walk$]
    # The LaFAN1 recipe's model and loss (experiments/lafan1.yaml): a linear head that starts at
    # the interpolation, residual synthesis, plain L1 on the in-betweens averaged per sequence.
    recipe@Clapping: [model.head.name=ais, model.head.interpolation_prior=true, model.head.mlp.depth=1, model.head.synthesis=residual, train.loss=l1, train.loss_frames=non_keyposes, train.loss_reduction=sequences, data.test_pattern=_Clapping$]
    recipe@Death: [model.head.name=ais, model.head.interpolation_prior=true, model.head.mlp.depth=1, model.head.synthesis=residual, train.loss=l1, train.loss_frames=non_keyposes, train.loss_reduction=sequences, data.test_pattern=_Death$]
    recipe@Idle: [model.head.name=ais, model.head.interpolation_prior=true, model.head.mlp.depth=1, model.head.synthesis=residual, train.loss=l1, train.loss_frames=non_keyposes, train.loss_reduction=sequences, data.test_pattern=_Idle$]
    recipe@Jump: [model.head.name=ais, model.head.interpolation_prior=true, model.head.mlp.depth=1, model.head.synthesis=residual, train.loss=l1, train.loss_frames=non_keyposes, train.loss_reduction=sequences, data.test_pattern=_Jump$]
    recipe@Punch: [model.head.name=ais, model.head.interpolation_prior=true, model.head.mlp.depth=1, model.head.synthesis=residual, train.loss=l1, train.loss_frames=non_keyposes, train.loss_reduction=sequences, data.test_pattern=_Punch$]
    recipe@Roll: [model.head.name=ais, model.head.interpolation_prior=true, model.head.mlp.depth=1, model.head.synthesis=residual, train.loss=l1, train.loss_frames=non_keyposes, train.loss_reduction=sequences, data.test_pattern=_Roll$]
    recipe@Run: [model.head.name=ais, model.head.interpolation_prior=true, model.head.mlp.depth=1, model.head.synthesis=residual, train.loss=l1, train.loss_frames=non_keyposes, train.loss_reduction=sequences, data.test_pattern=_Run$]
    recipe@RunningJump: [model.head.name=ais, model.head.interpolation_prior=true, model.head.mlp.depth=1, model.head.synthesis=residual, train.loss=l1, train.loss_frames=non_keyposes, train.loss_reduction=sequences, data.test_pattern=_RunningJump$]
    recipe@Sitting: [model.head.name=ais, model.head.interpolation_prior=true, model.head.mlp.depth=1, model.head.synthesis=residual, train.loss=l1, train.loss_frames=non_keyposes, train.loss_reduction=sequences, data.test_pattern=_Sitting$]
    recipe@Standing: [model.head.name=ais, model.head.interpolation_prior=true, model.head.mlp.depth=1, model.head.synthesis=residual, train.loss=l1, train.loss_frames=non_keyposes, train.loss_reduction=sequences, data.test_pattern=_Standing$]
    recipe@SwordSlash: [model.head.name=ais, model.head.interpolation_prior=true, model.head.mlp.depth=1, model.head.synthesis=residual, train.loss=l1, train.loss_frames=non_keyposes, train.loss_reduction=sequences, data.test_pattern=_SwordSlash$]
    recipe@Walk: [model.head.name=ais, model.head.interpolation_prior=true, model.head.mlp.depth=1, model.head.synthesis=residual, train.loss=l1, train.loss_frames=non_keyposes, train.loss_reduction=sequences, data.test_pattern=_Walk$]
    # The same, trained on the animator's own keys of the training actions (the production
    # schedule), the layout Prod tests.
    recipe_prod@Clapping: [model.head.name=ais, model.head.interpolation_prior=true, model.head.mlp.depth=1, model.head.synthesis=residual, train.loss=l1, train.loss_frames=non_keyposes, train.loss_reduction=sequences, schedule.name=production, schedule.augmentation=0, data.test_pattern=_Clapping$]
    recipe_prod@Death: [model.head.name=ais, model.head.interpolation_prior=true, model.head.mlp.depth=1, model.head.synthesis=residual, train.loss=l1, train.loss_frames=non_keyposes, train.loss_reduction=sequences, schedule.name=production, schedule.augmentation=0, data.test_pattern=_Death$]
    recipe_prod@Idle: [model.head.name=ais, model.head.interpolation_prior=true, model.head.mlp.depth=1, model.head.synthesis=residual, train.loss=l1, train.loss_frames=non_keyposes, train.loss_reduction=sequences, schedule.name=production, schedule.augmentation=0, data.test_pattern=_Idle$]
    recipe_prod@Jump: [model.head.name=ais, model.head.interpolation_prior=true, model.head.mlp.depth=1, model.head.synthesis=residual, train.loss=l1, train.loss_frames=non_keyposes, train.loss_reduction=sequences, schedule.name=production, schedule.augmentation=0, data.test_pattern=_Jump$]
    recipe_prod@Punch: [model.head.name=ais, model.head.interpolation_prior=true, model.head.mlp.depth=1, model.head.synthesis=residual, train.loss=l1, train.loss_frames=non_keyposes, train.loss_reduction=sequences, schedule.name=production, schedule.augmentation=0, data.test_pattern=_Punch$]
    recipe_prod@Roll: [model.head.name=ais, model.head.interpolation_prior=true, model.head.mlp.depth=1, model.head.synthesis=residual, train.loss=l1, train.loss_frames=non_keyposes, train.loss_reduction=sequences, schedule.name=production, schedule.augmentation=0, data.test_pattern=_Roll$]
    recipe_prod@Run: [model.head.name=ais, model.head.interpolation_prior=true, model.head.mlp.depth=1, model.head.synthesis=residual, train.loss=l1, train.loss_frames=non_keyposes, train.loss_reduction=sequences, schedule.name=production, schedule.augmentation=0, data.test_pattern=_Run$]
    recipe_prod@RunningJump: [model.head.name=ais, model.head.interpolation_prior=true, model.head.mlp.depth=1, model.head.synthesis=residual, train.loss=l1, train.loss_frames=non_keyposes, train.loss_reduction=sequences, schedule.name=production, schedule.augmentation=0, data.test_pattern=_RunningJump$]
    recipe_prod@Sitting: [model.head.name=ais, model.head.interpolation_prior=true, model.head.mlp.depth=1, model.head.synthesis=residual, train.loss=l1, train.loss_frames=non_keyposes, train.loss_reduction=sequences, schedule.name=production, schedule.augmentation=0, data.test_pattern=_Sitting$]
    recipe_prod@Standing: [model.head.name=ais, model.head.interpolation_prior=true, model.head.mlp.depth=1, model.head.synthesis=residual, train.loss=l1, train.loss_frames=non_keyposes, train.loss_reduction=sequences, schedule.name=production, schedule.augmentation=0, data.test_pattern=_Standing$]
    recipe_prod@SwordSlash: [model.head.name=ais, model.head.interpolation_prior=true, model.head.mlp.depth=1, model.head.synthesis=residual, train.loss=l1, train.loss_frames=non_keyposes, train.loss_reduction=sequences, schedule.name=production, schedule.augmentation=0, data.test_pattern=_SwordSlash$]
    recipe_prod@Walk: [model.head.name=ais, model.head.interpolation_prior=true, model.head.mlp.depth=1, model.head.synthesis=residual, train.loss=l1, train.loss_frames=non_keyposes, train.loss_reduction=sequences, schedule.name=production, schedule.augmentation=0, data.test_pattern=_Walk$]
    # recipe_prod on the spline: the head starts at the spline baseline (model.head.interpolation:
    # spline, docs/models.md), and the start is a candidate for the best checkpoint
    # (train.val_at_start), so that a fold keeps the spline unless training beats it on validation;
    # a quarter of the training clips (6 of 22) validate, where 5 % left one.
    spline_prod@Clapping: [model.head.name=ais, model.head.interpolation_prior=true, model.head.interpolation=spline, model.head.mlp.depth=1, model.head.synthesis=residual, train.loss=l1, train.loss_frames=non_keyposes, train.loss_reduction=sequences, schedule.name=production, schedule.augmentation=0, train.val_at_start=true, data.val_fraction=0.25, data.test_pattern=_Clapping$]
    spline_prod@Death: [model.head.name=ais, model.head.interpolation_prior=true, model.head.interpolation=spline, model.head.mlp.depth=1, model.head.synthesis=residual, train.loss=l1, train.loss_frames=non_keyposes, train.loss_reduction=sequences, schedule.name=production, schedule.augmentation=0, train.val_at_start=true, data.val_fraction=0.25, data.test_pattern=_Death$]
    spline_prod@Idle: [model.head.name=ais, model.head.interpolation_prior=true, model.head.interpolation=spline, model.head.mlp.depth=1, model.head.synthesis=residual, train.loss=l1, train.loss_frames=non_keyposes, train.loss_reduction=sequences, schedule.name=production, schedule.augmentation=0, train.val_at_start=true, data.val_fraction=0.25, data.test_pattern=_Idle$]
    spline_prod@Jump: [model.head.name=ais, model.head.interpolation_prior=true, model.head.interpolation=spline, model.head.mlp.depth=1, model.head.synthesis=residual, train.loss=l1, train.loss_frames=non_keyposes, train.loss_reduction=sequences, schedule.name=production, schedule.augmentation=0, train.val_at_start=true, data.val_fraction=0.25, data.test_pattern=_Jump$]
    spline_prod@Punch: [model.head.name=ais, model.head.interpolation_prior=true, model.head.interpolation=spline, model.head.mlp.depth=1, model.head.synthesis=residual, train.loss=l1, train.loss_frames=non_keyposes, train.loss_reduction=sequences, schedule.name=production, schedule.augmentation=0, train.val_at_start=true, data.val_fraction=0.25, data.test_pattern=_Punch$]
    spline_prod@Roll: [model.head.name=ais, model.head.interpolation_prior=true, model.head.interpolation=spline, model.head.mlp.depth=1, model.head.synthesis=residual, train.loss=l1, train.loss_frames=non_keyposes, train.loss_reduction=sequences, schedule.name=production, schedule.augmentation=0, train.val_at_start=true, data.val_fraction=0.25, data.test_pattern=_Roll$]
    spline_prod@Run: [model.head.name=ais, model.head.interpolation_prior=true, model.head.interpolation=spline, model.head.mlp.depth=1, model.head.synthesis=residual, train.loss=l1, train.loss_frames=non_keyposes, train.loss_reduction=sequences, schedule.name=production, schedule.augmentation=0, train.val_at_start=true, data.val_fraction=0.25, data.test_pattern=_Run$]
    spline_prod@RunningJump: [model.head.name=ais, model.head.interpolation_prior=true, model.head.interpolation=spline, model.head.mlp.depth=1, model.head.synthesis=residual, train.loss=l1, train.loss_frames=non_keyposes, train.loss_reduction=sequences, schedule.name=production, schedule.augmentation=0, train.val_at_start=true, data.val_fraction=0.25, data.test_pattern=_RunningJump$]
    spline_prod@Sitting: [model.head.name=ais, model.head.interpolation_prior=true, model.head.interpolation=spline, model.head.mlp.depth=1, model.head.synthesis=residual, train.loss=l1, train.loss_frames=non_keyposes, train.loss_reduction=sequences, schedule.name=production, schedule.augmentation=0, train.val_at_start=true, data.val_fraction=0.25, data.test_pattern=_Sitting$]
    spline_prod@Standing: [model.head.name=ais, model.head.interpolation_prior=true, model.head.interpolation=spline, model.head.mlp.depth=1, model.head.synthesis=residual, train.loss=l1, train.loss_frames=non_keyposes, train.loss_reduction=sequences, schedule.name=production, schedule.augmentation=0, train.val_at_start=true, data.val_fraction=0.25, data.test_pattern=_Standing$]
    spline_prod@SwordSlash: [model.head.name=ais, model.head.interpolation_prior=true, model.head.interpolation=spline, model.head.mlp.depth=1, model.head.synthesis=residual, train.loss=l1, train.loss_frames=non_keyposes, train.loss_reduction=sequences, schedule.name=production, schedule.augmentation=0, train.val_at_start=true, data.val_fraction=0.25, data.test_pattern=_SwordSlash$]
    spline_prod@Walk: [model.head.name=ais, model.head.interpolation_prior=true, model.head.interpolation=spline, model.head.mlp.depth=1, model.head.synthesis=residual, train.loss=l1, train.loss_frames=non_keyposes, train.loss_reduction=sequences, schedule.name=production, schedule.augmentation=0, train.val_at_start=true, data.val_fraction=0.25, data.test_pattern=_Walk$]
    # spline_prod validated on unseen actions: data.val_group holds out whole actions (both
    # characters; 3 of the 11 training actions), where spline_prod's clip split put one
    # character of an action in validation and the other in training, so that validation
    # rewarded what the held-out action's test does not.
    spline_group@Clapping: [model.head.name=ais, model.head.interpolation_prior=true, model.head.interpolation=spline, model.head.mlp.depth=1, model.head.synthesis=residual, train.loss=l1, train.loss_frames=non_keyposes, train.loss_reduction=sequences, schedule.name=production, schedule.augmentation=0, train.val_at_start=true, data.val_fraction=0.25, 'data.val_group=_([A-Za-z]+)$', data.test_pattern=_Clapping$]
    spline_group@Death: [model.head.name=ais, model.head.interpolation_prior=true, model.head.interpolation=spline, model.head.mlp.depth=1, model.head.synthesis=residual, train.loss=l1, train.loss_frames=non_keyposes, train.loss_reduction=sequences, schedule.name=production, schedule.augmentation=0, train.val_at_start=true, data.val_fraction=0.25, 'data.val_group=_([A-Za-z]+)$', data.test_pattern=_Death$]
    spline_group@Idle: [model.head.name=ais, model.head.interpolation_prior=true, model.head.interpolation=spline, model.head.mlp.depth=1, model.head.synthesis=residual, train.loss=l1, train.loss_frames=non_keyposes, train.loss_reduction=sequences, schedule.name=production, schedule.augmentation=0, train.val_at_start=true, data.val_fraction=0.25, 'data.val_group=_([A-Za-z]+)$', data.test_pattern=_Idle$]
    spline_group@Jump: [model.head.name=ais, model.head.interpolation_prior=true, model.head.interpolation=spline, model.head.mlp.depth=1, model.head.synthesis=residual, train.loss=l1, train.loss_frames=non_keyposes, train.loss_reduction=sequences, schedule.name=production, schedule.augmentation=0, train.val_at_start=true, data.val_fraction=0.25, 'data.val_group=_([A-Za-z]+)$', data.test_pattern=_Jump$]
    spline_group@Punch: [model.head.name=ais, model.head.interpolation_prior=true, model.head.interpolation=spline, model.head.mlp.depth=1, model.head.synthesis=residual, train.loss=l1, train.loss_frames=non_keyposes, train.loss_reduction=sequences, schedule.name=production, schedule.augmentation=0, train.val_at_start=true, data.val_fraction=0.25, 'data.val_group=_([A-Za-z]+)$', data.test_pattern=_Punch$]
    spline_group@Roll: [model.head.name=ais, model.head.interpolation_prior=true, model.head.interpolation=spline, model.head.mlp.depth=1, model.head.synthesis=residual, train.loss=l1, train.loss_frames=non_keyposes, train.loss_reduction=sequences, schedule.name=production, schedule.augmentation=0, train.val_at_start=true, data.val_fraction=0.25, 'data.val_group=_([A-Za-z]+)$', data.test_pattern=_Roll$]
    spline_group@Run: [model.head.name=ais, model.head.interpolation_prior=true, model.head.interpolation=spline, model.head.mlp.depth=1, model.head.synthesis=residual, train.loss=l1, train.loss_frames=non_keyposes, train.loss_reduction=sequences, schedule.name=production, schedule.augmentation=0, train.val_at_start=true, data.val_fraction=0.25, 'data.val_group=_([A-Za-z]+)$', data.test_pattern=_Run$]
    spline_group@RunningJump: [model.head.name=ais, model.head.interpolation_prior=true, model.head.interpolation=spline, model.head.mlp.depth=1, model.head.synthesis=residual, train.loss=l1, train.loss_frames=non_keyposes, train.loss_reduction=sequences, schedule.name=production, schedule.augmentation=0, train.val_at_start=true, data.val_fraction=0.25, 'data.val_group=_([A-Za-z]+)$', data.test_pattern=_RunningJump$]
    spline_group@Sitting: [model.head.name=ais, model.head.interpolation_prior=true, model.head.interpolation=spline, model.head.mlp.depth=1, model.head.synthesis=residual, train.loss=l1, train.loss_frames=non_keyposes, train.loss_reduction=sequences, schedule.name=production, schedule.augmentation=0, train.val_at_start=true, data.val_fraction=0.25, 'data.val_group=_([A-Za-z]+)$', data.test_pattern=_Sitting$]
    spline_group@Standing: [model.head.name=ais, model.head.interpolation_prior=true, model.head.interpolation=spline, model.head.mlp.depth=1, model.head.synthesis=residual, train.loss=l1, train.loss_frames=non_keyposes, train.loss_reduction=sequences, schedule.name=production, schedule.augmentation=0, train.val_at_start=true, data.val_fraction=0.25, 'data.val_group=_([A-Za-z]+)$', data.test_pattern=_Standing$]
    spline_group@SwordSlash: [model.head.name=ais, model.head.interpolation_prior=true, model.head.interpolation=spline, model.head.mlp.depth=1, model.head.synthesis=residual, train.loss=l1, train.loss_frames=non_keyposes, train.loss_reduction=sequences, schedule.name=production, schedule.augmentation=0, train.val_at_start=true, data.val_fraction=0.25, 'data.val_group=_([A-Za-z]+)$', data.test_pattern=_SwordSlash$]
    spline_group@Walk: [model.head.name=ais, model.head.interpolation_prior=true, model.head.interpolation=spline, model.head.mlp.depth=1, model.head.synthesis=residual, train.loss=l1, train.loss_frames=non_keyposes, train.loss_reduction=sequences, schedule.name=production, schedule.augmentation=0, train.val_at_start=true, data.val_fraction=0.25, 'data.val_group=_([A-Za-z]+)$', data.test_pattern=_Walk$]
data:
  source: files
  paths: [../../shared/data/quaternius]
  window: 24
  eval_window: 48
  eval_stride: 48
train:
  batch_size: 8
  val_every: 200
