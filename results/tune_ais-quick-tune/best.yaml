# The best trial of each variant, written by: ais tune experiments/tune_ais.yaml --trials 50 --jobs 2
# Reuse: ais run experiments/tune_ais.yaml results/tune_ais-quick-tune/best.yaml  (docs/tuning.md)
experiment.name: tune_ais-tuned
experiment.scale: quick
experiment.seeds: [0]
experiment.variants:
  "ais_bilstm":
    - "model.head.name=ais"
    - "schedule.name=dba"
    - "schedule.augmentation=2"
    - "train.val_metric=keyframe_sets"
    - "train.optim.lr=0.003718007228775779"
    - "train.optim.weight_decay=1.6489087833382353e-05"
    - "model.encoder.bilstm.layers=1"
    - "model.encoder.bilstm.hidden=64"
    - "model.head.mlp.depth=3"
    - "model.head.mlp.width=128"
