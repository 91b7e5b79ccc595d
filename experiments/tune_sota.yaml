# The paper's fair-tuning protocol for the state of the art: every SOTA baseline of table_sota
# (Δ-Interpolator, CITL, CondMDI) tuned with Optuna, 50 trials per method, over its optimiser and
# architecture parameters, on validation STL1 (validation clips of the training data, never the
# test set). Each method keeps its own training schedule (table_sota.yaml), but every trial is
# validated on the same keys, the keyframe sets' (Algo, Rand, Prod) on the validation windows
# (train.val_metric: keyframe_sets): on its own schedule's keys, Δ-Interpolator was tuned for
# gaps of 5 frames and lost on every set (docs/tuning.md).
#   ais tune experiments/tune_sota.yaml --trials 50 --jobs 2            # quick scale (default)
# Then the SOTA table with the tuned baselines (docs/tuning.md):
#   ais run experiments/table_sota.yaml variants=tuned
defaults: table_sota.yaml
experiment:
  name: tune_sota
tune:
  trials: 50
  objective: {metric: keyframe_sets, direction: minimize}
  sampler: {name: tpe, seed: 0, startup_trials: 10}
  pruner: {name: median, startup_trials: 5}
  space:                                    # every method: its optimiser
    train.optim.lr: {type: float, low: 1.0e-4, high: 5.0e-3, log: true}
    train.optim.weight_decay: {type: float, low: 1.0e-6, high: 1.0e-2, log: true}
  variants:                                 # and its own architecture (widths divide the heads)
    delta_interpolator:
      model.encoder.delta_interpolator.width: {type: categorical, choices: [32, 64, 128]}
      model.encoder.delta_interpolator.blocks: {type: int, low: 1, high: 4}
      model.encoder.delta_interpolator.dropout: {type: float, low: 0.0, high: 0.3}
    citl:
      model.encoder.citl.width: {type: categorical, choices: [32, 64, 128]}
      model.encoder.citl.encoder_layers: {type: int, low: 1, high: 3}
      model.encoder.citl.decoder_layers: {type: int, low: 1, high: 3}
      model.encoder.citl.feedforward: {type: categorical, choices: [64, 128, 256]}
      model.encoder.citl.dropout: {type: float, low: 0.0, high: 0.3}
    condmdi:
      model.head.condmdi.width: {type: categorical, choices: [16, 32, 64]}
      model.head.condmdi.multipliers: {type: categorical, choices: [[1, 2], [1, 2, 2], [1, 2, 2, 2]]}
      model.head.condmdi.dropout: {type: float, low: 0.0, high: 0.3}
