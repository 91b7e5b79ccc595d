# The best trial of each variant, written by: ais tune experiments/tune_sota.yaml --trials 50 --jobs 2
# Reuse: ais run experiments/tune_sota.yaml results/tune_sota-quick-tune/best.yaml  (docs/tuning.md)
experiment.name: tune_sota-tuned
experiment.scale: quick
experiment.seeds: [0]
experiment.variants:
  "delta_interpolator":
    - "model.encoder.name=delta_interpolator"
    - "model.head.name=slerp_offset"
    - "model.head.mlp.depth=1"
    - "schedule.name=uniform"
    - "schedule.interval=5"
    - "schedule.augmentation=0"
    - "train.val_metric=stl1"
    - "train.optim.lr=0.003274127435518372"
    - "train.optim.weight_decay=0.0071556821617548725"
    - "model.encoder.delta_interpolator.width=64"
    - "model.encoder.delta_interpolator.blocks=3"
    - "model.encoder.delta_interpolator.dropout=0.2776789914877983"
  "citl":
    - "model.encoder.name=citl"
    - "model.head.name=direct"
    - "model.head.mlp.depth=1"
    - "model.recentre=true"
    - "schedule.name=random"
    - "schedule.ratio=0.85"
    - "schedule.augmentation=0"
    - "train.val_metric=stl1"
    - "train.optim.lr=0.004007689219523464"
    - "train.optim.weight_decay=3.3825763433583613e-06"
    - "model.encoder.citl.width=128"
    - "model.encoder.citl.encoder_layers=1"
    - "model.encoder.citl.decoder_layers=3"
    - "model.encoder.citl.feedforward=128"
    - "model.encoder.citl.dropout=0.0908662990701005"
  "condmdi":
    - "model.encoder.name=identity"
    - "model.head.name=condmdi"
    - "schedule.name=random"
    - "schedule.ratio=0.9"
    - "schedule.augmentation=0"
    - "train.val_metric=stl1"
    - "train.optim.lr=0.0016502913558961135"
    - "train.optim.weight_decay=4.5758203177389805e-06"
    - "model.head.condmdi.width=64"
    - "model.head.condmdi.multipliers=[1, 2, 2, 2]"
    - "model.head.condmdi.dropout=0.000160178105587383"
