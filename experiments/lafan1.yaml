# AIS-BiLSTM on the LaFAN1 benchmark protocol (train subjects 1-4, test subject 5: the clips in
# ../shared/data/lafan1), trained with a random keypose schedule as in the paper, scored with L2P,
# L2Q and NPSS at gaps 5/15/30/45 beside the classical baselines (Zero-V, SLERP = the benchmark's
# Interp, spline).
#   ais run experiments/lafan1.yaml scale=quick --jobs 2
#   ais run experiments/lafan1.yaml scale=medium --jobs 2   # 3 seeds
#   ais run experiments/lafan1.yaml scale=paper
defaults: base.yaml
experiment:
  name: lafan1
  seeds: [0]
  scale: quick
  scales:
    quick: [train.steps=1500, data.window=65, model.encoder.transformer.width=64,
            model.encoder.transformer.layers=2, model.encoder.transformer.heads=4,
            model.encoder.transformer.feedforward=128]
    # 3 seeds, a wider model trained about 11x longer (16,000 steps: 20-25 min per run on one
    # core); one torch thread per run for --jobs 2.
    medium: ["experiment.seeds=[0,1,2]", train.steps=16000, data.window=65, model.encoder.bilstm.hidden=96,
             model.head.mlp.width=96, train.val_every=1000, train.threads=1,
             model.encoder.transformer.width=96, model.encoder.transformer.layers=2,
             model.encoder.transformer.heads=4, model.encoder.transformer.feedforward=192]
    paper: [train.steps=50000, data.window=65, model.encoder.bilstm.hidden=256, model.head.mlp.width=256,
            train.val_every=2000, train.batch_size=32]
  # Two rows (issue 18): `ais_bilstm` is the paper-faithful one (the random schedule, r = 0.8);
  # `recipe` keeps that schedule and adds the LaFAN1 literature's ingredients: it picks its best
  # checkpoint by the LaFAN1 L2P of clips held out of subjects 1-4 (never subject 5), mirrors the
  # training clips, turns its training windows to face +X at frame 9 as the benchmark turns its
  # test windows, adds time features and an FK position loss, and starts its head at the
  # `spline_incoming` baseline (the context's velocity into the transition; docs/models.md), gated
  # by gamma; `transformer_recipe` is the recipe on the Transformer encoder. What each ingredient
  # gives: experiments/lafan1_ablation.yaml, whose rows took apart the recipe before it dropped the
  # benchmark's transition layout as its schedule (worse on validation, 0.803 against 0.768: the
  # ablation's `without_transition` row is this recipe). Why the head is linear, its synthesis
  # residual, the loss plain L1 on the in-betweens averaged per sequence (not the paper's
  # uncertainty-weighted L1): experiments/lafan1_heads.yaml.
  variants:
    ais_bilstm: [model.head.name=ais]
    recipe: [model.head.name=ais,
             data.mirror=true, data.facing_frame=9, model.time_features=true, train.fk_loss_weight=0.1,
             model.head.interpolation_prior=true, model.head.interpolation=spline_incoming,
             model.head.spline_gate=true, train.val_metric=lafan1_l2p, model.head.mlp.depth=1,
             model.head.synthesis=residual, train.loss_reduction=sequences, train.loss=l1,
             train.loss_frames=non_keyposes]
    # The same recipe on the Transformer encoder (sizes per scale above: about the Bi-LSTM's cost).
    transformer_recipe: [model.encoder.name=transformer, model.head.name=ais,
                         data.mirror=true, data.facing_frame=9,
                         model.time_features=true, train.fk_loss_weight=0.1, model.head.interpolation_prior=true,
                         model.head.interpolation=spline_incoming, model.head.spline_gate=true,
                         train.val_metric=lafan1_l2p, model.head.mlp.depth=1, model.head.synthesis=residual,
                         train.loss_reduction=sequences, train.loss=l1, train.loss_frames=non_keyposes]
  baselines: [zero_velocity, slerp, spline, spline_incoming]
data:
  source: files
  paths: [../../shared/data/lafan1]
  test_pattern: subject5
  window: 65
  eval_window: 65
  eval_stride: 40
# The random schedule alone, as the paper and prior work train on LaFAN1 (no DBA augmentation).
schedule: {name: random, ratio: 0.8, augmentation: 0}
eval:
  sets: [lafan1]
