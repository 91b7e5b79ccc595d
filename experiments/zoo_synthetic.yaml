# A shipped zoo model (docs/models.md, "Model zoo"; scripts/train_zoo.sh trains it): the paper's
# AIS-BiLSTM (DBA schedule with augmentation level 2, uncertainty-weighted L1) on generated
# production-style data of the default experiment's rig (base.yaml: D = 64, studio style), as
# table_a_heads.yaml's `ais` row at the medium scale, seed 0: 1.5 h of clips (dataset seed 1),
# Bi-LSTM 96 per direction, 6,000 steps. Its held-out set is the run's own test split (10 % of the
# clips, split seed 0: 21 clips), which `ais eval --test-fraction 0.1 --seed 0` reproduces on the
# same clips written out by `ais generate --hours 1.5 --pose-dim 64 --seed 1 --style studio`.
#   ais train --config experiments/zoo_synthetic.yaml --run-dir runs/zoo/synthetic_studio
defaults: base.yaml
data:
  generator: {hours: 1.5}
  test_fraction: 0.1
model:
  encoder:
    bilstm: {hidden: 96}
  head:
    name: ais
    mlp: {width: 96}
train:
  steps: 6000
  val_every: 500
  threads: 1
