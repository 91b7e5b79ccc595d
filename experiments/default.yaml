# The README's main job: AIS-BiLSTM and two classical baselines (SLERP, spline) on generated
# production-style data, trained briefly and evaluated on the Algo, Rand and Prod sets.
#   ais run experiments/default.yaml            # a few minutes on 2 cores
#   ais run experiments/default.yaml train.steps=3000
defaults: base.yaml
experiment:
  name: default
  seeds: [0]
  variants:
    ais_bilstm: [model.head.name=ais]
    direct_bilstm: [model.head.name=direct]
  baselines: [slerp, spline]
train:
  steps: 1000
