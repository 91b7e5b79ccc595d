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
    - "train.val_metric=keyframe_sets"
    - "train.optim.lr=0.0036960821114510106"
    - "train.optim.weight_decay=3.69501965142176e-06"
    - "model.encoder.delta_interpolator.width=64"
    - "model.encoder.delta_interpolator.blocks=4"
    - "model.encoder.delta_interpolator.dropout=0.12662262485481046"
  "citl":
    - "model.encoder.name=citl"
    - "model.head.name=direct"
    - "model.head.mlp.depth=1"
    - "model.recentre=true"
    - "schedule.name=random"
    - "schedule.ratio=0.85"
    - "schedule.augmentation=0"
    - "train.val_metric=keyframe_sets"
    - "train.optim.lr=0.004653797197435615"
    - "train.optim.weight_decay=6.5050958923140626e-06"
    - "model.encoder.citl.width=128"
    - "model.encoder.citl.encoder_layers=1"
    - "model.encoder.citl.decoder_layers=1"
    - "model.encoder.citl.feedforward=128"
    - "model.encoder.citl.dropout=0.08862851539663338"
  "condmdi":
    - "model.encoder.name=identity"
    - "model.head.name=condmdi"
    - "schedule.name=random"
    - "schedule.ratio=0.9"
    - "schedule.augmentation=0"
    - "train.val_metric=keyframe_sets"
    - "train.optim.lr=0.0028168643652209014"
    - "train.optim.weight_decay=9.6921619753435e-06"
    - "model.head.condmdi.width=64"
    - "model.head.condmdi.multipliers=[1, 2]"
    - "model.head.condmdi.dropout=0.016302134918421585"
