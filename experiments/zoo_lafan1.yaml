# The LaFAN1 zoo model (docs/models.md, "Model zoo"): `scripts/train_zoo.sh lafan1` trains it here
# and registers it in the user zoo only, since LaFAN1's licence (CC BY-NC-ND 4.0) forbids
# distributing models trained on it. It is experiments/lafan1.yaml's `recipe` row at the medium
# scale (16,000 steps, Bi-LSTM 96 per direction; 20-25 min on one core), seed 0: mirrored
# training clips, windows turned to face +X at frame 9, time features, an FK position loss, the
# head starting at the spline_incoming baseline, and checkpoints picked by the LaFAN1 L2P of clips
# held out of subjects 1-4 (never subject 5).
#   ais train --config experiments/zoo_lafan1.yaml --run-dir runs/zoo/lafan1
defaults: base.yaml
data:
  source: files
  paths: [../../shared/data/lafan1]
  test_pattern: subject5
  window: 65
  eval_window: 65
  eval_stride: 40
  mirror: true
  facing_frame: 9
# lafan1.yaml's schedule: random keys, r = 0.8, no augmentation.
schedule: {name: random, ratio: 0.8, augmentation: 0}
eval:
  sets: [lafan1]
model:
  time_features: true
  encoder:
    bilstm: {hidden: 96}
  head:
    name: ais
    interpolation_prior: true
    interpolation: spline_incoming
    spline_gate: true
    synthesis: residual
    mlp: {depth: 1, width: 96}
train:
  steps: 16000
  val_every: 1000
  threads: 1
  fk_loss_weight: 0.1
  val_metric: lafan1_l2p
  loss: l1
  loss_frames: non_keyposes
  loss_reduction: sequences
