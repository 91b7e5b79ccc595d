# Why the LaFAN1 recipe stayed at the interpolation baseline (issue 18): the head's MLP depth, the
# gap weighting, the loss, its reduction and the AIS synthesis path, on the benchmark layout (10 context frames, a transition of 5-45
# frames, the target), train subjects 1-4, test subject 5, the data and scales of lafan1.yaml.
# `recipe_deep_head` is lafan1.yaml's recipe as it was until this study (every head MLP with one
# hidden layer: depth 2); the other recipe rows change one thing each.
# `interp_offset_*` is aislib's twin of the independent plain-PyTorch model of
# scripts/lafan1_reference.py (results/lafan1_reference-*.md): interpolation + offset, plain L1.
#   ais run experiments/lafan1_heads.yaml scale=quick --jobs 2   # 36 runs, 3 seeds
defaults: base.yaml
experiment:
  name: lafan1_heads
  seeds: [0]
  scale: quick
  scales:
    quick: ["experiment.seeds=[0,1,2]", train.steps=1500, data.window=65]
    medium: ["experiment.seeds=[0,1,2]", train.steps=6000, data.window=65, model.encoder.bilstm.hidden=96,
             model.head.mlp.width=96, train.val_every=500, train.threads=1]
  variants:
    recipe_deep_head: [model.head.name=ais, model.head.mlp.depth=2, schedule.name=transition,
                       data.mirror=true, model.time_features=true, train.fk_loss_weight=0.1,
                       model.head.interpolation_prior=true, train.val_metric=lafan1_l2p]
    recipe_linear_head: [model.head.name=ais, model.head.mlp.depth=1, schedule.name=transition,
                         data.mirror=true, model.time_features=true, train.fk_loss_weight=0.1,
                         model.head.interpolation_prior=true, train.val_metric=lafan1_l2p]
    recipe_linear_head_inverse: [model.head.name=ais, model.head.mlp.depth=1, schedule.name=transition,
                                 schedule.transition.weighting=inverse, data.mirror=true,
                                 model.time_features=true, train.fk_loss_weight=0.1,
                                 model.head.interpolation_prior=true, train.val_metric=lafan1_l2p]
    recipe_linear_head_l1: [model.head.name=ais, model.head.mlp.depth=1, schedule.name=transition,
                            data.mirror=true, model.time_features=true, train.fk_loss_weight=0.1,
                            model.head.interpolation_prior=true, train.val_metric=lafan1_l2p,
                            train.loss=l1, train.loss_frames=non_keyposes]
    # The loss averaged per sequence (train.loss_reduction), so that the batch's short
    # transitions weigh as much as its long ones (the reference loop draws one gap per batch).
    recipe_linear_head_sequences: [model.head.name=ais, model.head.mlp.depth=1, schedule.name=transition,
                                   data.mirror=true, model.time_features=true, train.fk_loss_weight=0.1,
                                   model.head.interpolation_prior=true, train.val_metric=lafan1_l2p,
                                   train.loss_reduction=sequences]
    # AIS with residual synthesis (p_synth = p_interp + MLP(h), beta starting at 0.5): the recipe
    # of lafan1.yaml, and without the per-sequence loss.
    recipe_residual_sequences: [model.head.name=ais, model.head.mlp.depth=1, model.head.synthesis=residual,
                                schedule.name=transition, data.mirror=true, model.time_features=true,
                                train.fk_loss_weight=0.1, model.head.interpolation_prior=true,
                                train.val_metric=lafan1_l2p, train.loss_reduction=sequences]
    recipe_residual: [model.head.name=ais, model.head.mlp.depth=1, model.head.synthesis=residual,
                      schedule.name=transition, data.mirror=true, model.time_features=true,
                      train.fk_loss_weight=0.1, model.head.interpolation_prior=true,
                      train.val_metric=lafan1_l2p]
    interp_offset_linear_sequences: [model.head.name=interp_offset, model.head.mlp.depth=1,
                                     model.head.interpolation_prior=true, schedule.name=transition,
                                     train.loss=l1, train.loss_frames=non_keyposes,
                                     train.loss_reduction=sequences]
    # AIS (residual synthesis, linear head, prior) with interp_offset_linear_sequences' plain
    # training: which of the recipe's other ingredients holds AIS at Interp.
    ais_plain_sequences: [model.head.name=ais, model.head.mlp.depth=1, model.head.synthesis=residual,
                          model.head.interpolation_prior=true, schedule.name=transition, train.loss=l1,
                          train.loss_frames=non_keyposes, train.loss_reduction=sequences]
    ais_plain_sequences_uncertainty: [model.head.name=ais, model.head.mlp.depth=1,
                                      model.head.synthesis=residual, model.head.interpolation_prior=true,
                                      schedule.name=transition, train.loss_frames=non_keyposes,
                                      train.loss_reduction=sequences]
    interp_offset_linear: [model.head.name=interp_offset, model.head.mlp.depth=1,
                           model.head.interpolation_prior=true, schedule.name=transition,
                           train.loss=l1, train.loss_frames=non_keyposes]
    interp_offset_deep: [model.head.name=interp_offset, model.head.mlp.depth=2,
                         model.head.interpolation_prior=true, schedule.name=transition,
                         train.loss=l1, train.loss_frames=non_keyposes]
  baselines: [zero_velocity, slerp, spline]
data:
  source: files
  paths: [../../shared/data/lafan1]
  test_pattern: subject5
  window: 65
  eval_window: 65
  eval_stride: 40
schedule: {name: random, ratio: 0.8, augmentation: 0}
eval:
  sets: [lafan1]
