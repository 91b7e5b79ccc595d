# A tiny AIS-BiLSTM for smoke tests and debugging on a CPU (D = 12).
#   ais model summary --config experiments/model_tiny.yaml
# Override a value, e.g.:
#   ais model summary --config experiments/model_tiny.yaml --set model.encoder.bilstm.hidden=32
model:
  rig: {rotations: 1, translations: 2}
  encoder:
    name: bilstm
    bilstm: {layers: 1, hidden: 16}
  head:
    name: ais
    mlp: {depth: 2, width: 32, activation: leaky_relu}
