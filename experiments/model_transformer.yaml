# The AIS head on a Transformer encoder (the paper's future work for long gaps).
#   ais model summary --config experiments/model_transformer.yaml
# Override a value, e.g. learned positions:
#   ais model summary --config experiments/model_transformer.yaml --set model.encoder.transformer.positions=learned
model:
  rig:
    rotations: 96
    translations: 6
    scalars: 2
  encoder:
    name: transformer
    transformer:
      layers: 4
      heads: 8
      width: 256
      feedforward: 1024
      dropout: 0.1
      positions: sinusoidal   # sinusoidal | learned
      max_length: 1024        # learned positions only
      activation: gelu
  head:
    name: ais
    mlp: {depth: 2, width: 256, activation: leaky_relu}
  enforce_keyposes: true
