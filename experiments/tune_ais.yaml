# The same protocol for AIS-BiLSTM (tune_sota.yaml tunes the baselines): 50 trials over its
# optimiser and architecture parameters, with its own schedule (DBA + aug. 2), on validation STL1
# of the keyframe sets' keys, as the baselines (train.val_metric: keyframe_sets).
#   ais tune experiments/tune_ais.yaml --trials 50 --jobs 2             # quick scale (default)
# Then: ais run experiments/table_sota.yaml variants=tuned   (docs/tuning.md)
defaults: table_sota.yaml
experiment:
  name: tune_ais
tune:
  trials: 50
  objective: {metric: keyframe_sets, direction: minimize}
  sampler: {name: tpe, seed: 0, startup_trials: 10}
  pruner: {name: median, startup_trials: 5}
  space:
    train.optim.lr: {type: float, low: 1.0e-4, high: 5.0e-3, log: true}
    train.optim.weight_decay: {type: float, low: 1.0e-6, high: 1.0e-2, log: true}
  variants:
    ais_bilstm:
      model.encoder.bilstm.layers: {type: int, low: 1, high: 3}
      model.encoder.bilstm.hidden: {type: categorical, choices: [32, 64, 128]}
      model.head.mlp.depth: {type: int, low: 1, high: 3}
      model.head.mlp.width: {type: categorical, choices: [32, 64, 128]}
