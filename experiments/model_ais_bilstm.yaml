# AIS-BiLSTM as in the paper: a 2-layer Bi-LSTM (256 units per direction) feeding the AIS head.
#   ais model summary --config experiments/model_ais_bilstm.yaml
# Override any value from the command line, e.g. the head for the ablation study:
#   ais model summary --config experiments/model_ais_bilstm.yaml --set model.head.name=slerp_offset
model:
  # D comes from the rig. The paper's in-house rig has D = 596 but its split is not published:
  # this synthetic layout has the same D (96 x 6D + 6 x 3 + 2). Training takes D from the data.
  rig:
    rotations: 96
    translations: 6
    scalars: 2
  encoder:
    name: bilstm
    bilstm:
      layers: 2
      hidden: 256          # per direction, H = 512
      dropout: 0.0
      input_projection: 0  # S0 feeds the LSTM directly
  head:
    name: ais              # ais | direct | slerp_offset | linear6d_offset | previous_offset |
                           # interp_only | interp_offset | fixed_gate
    mlp:                   # shared by MLP^alpha, MLP^synth, MLP^beta
      depth: 2
      width: 256
      activation: leaky_relu
      dropout: 0.0
  enforce_keyposes: true   # write the input keyposes back at key frames
