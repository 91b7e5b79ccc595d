# What each ingredient of the LaFAN1 recipe gives (issue 18): the rows of lafan1.yaml (the
# paper-faithful `ais_bilstm` and the full `recipe`) plus one row per ingredient added alone to the
# paper-faithful row, at the same scales and protocol (train subjects 1-4, test subject 5).
#   ais run experiments/lafan1_ablation.yaml scale=quick --jobs 2   # 7 runs, 1 seed
#   ais run experiments/lafan1_ablation.yaml scale=quick "experiment.seeds=[0,1,2]" --jobs 2
defaults: lafan1.yaml
experiment:
  name: lafan1_ablation
  variants:
    with_transition: [model.head.name=ais, schedule.name=transition]
    with_mirror: [model.head.name=ais, data.mirror=true]
    with_time: [model.head.name=ais, model.time_features=true]
    with_fk: [model.head.name=ais, train.fk_loss_weight=0.1]
    with_prior: [model.head.name=ais, model.head.interpolation_prior=true]
    with_l2p_validation: [model.head.name=ais, train.val_metric=lafan1_l2p]
    with_linear_head: [model.head.name=ais, model.head.mlp.depth=1]
    with_residual_synthesis: [model.head.name=ais, model.head.synthesis=residual]
    with_sequence_loss: [model.head.name=ais, train.loss_reduction=sequences]
