# Table (a) of the paper: the eight prediction heads, each with the Bi-LSTM encoder, trained on the
# DBA schedule with augmentation level 2, evaluated on the Algo, Rand and Prod sets.
#   ais run experiments/table_a_heads.yaml scale=quick            # generated data, one seed, a smoke test (< 10 min on 2 cores)
#   ais run experiments/table_a_heads.yaml scale=medium --jobs 2   # 3 seeds, 21 held-out clips (results/table_a_heads-medium.md)
#   ais run experiments/table_a_heads.yaml scale=paper --jobs 4   # the paper's protocol
#   ais run experiments/table_a_heads.yaml scale=quick train.steps=300   # any key can be overridden
defaults: base.yaml
experiment:
  name: table_a_heads
  seeds: [0]
  scale: quick
  scales:
    quick: []
    # >= 20 held-out clips (1.5 h of generated data, 10 % by clip); every run on one torch thread so
    # that --jobs 2 keeps both cores busy.
    medium: ["experiment.seeds=[0,1,2]", data.generator.hours=1.5, data.test_fraction=0.1, model.encoder.bilstm.hidden=96,
             model.head.mlp.width=96, train.steps=6000, train.val_every=500, train.threads=1]
    paper: [data.generator.hours=8.5, data.generator.pose_dim=596, data.window=224, data.eval_window=224,
            data.eval_stride=224, model.encoder.bilstm.hidden=256, model.head.mlp.width=256,
            train.steps=100000, train.val_every=2000, train.optim.lr=0.001, train.workers=4]
  variants:
    direct: [model.head.name=direct]
    slerp_offset: [model.head.name=slerp_offset]
    linear6d_offset: [model.head.name=linear6d_offset]
    previous_offset: [model.head.name=previous_offset]
    interp_only: [model.head.name=interp_only]
    interp_offset: [model.head.name=interp_offset]
    fixed_gate: [model.head.name=fixed_gate]
    ais: [model.head.name=ais]
  baselines: [slerp, spline]
  # The paper's claims (Table a), each checked by a paired bootstrap over seeds x held-out sequences.
  claims:
    ais_best:
      text: AIS has the best STL1 on all three sets
      better: [ais]
      than: [direct, slerp_offset, linear6d_offset, previous_offset, interp_only, interp_offset, fixed_gate]
    direct_worst:
      text: Direct synthesis is the worst head
      better: [slerp_offset, linear6d_offset, previous_offset, interp_only, interp_offset, fixed_gate, ais]
      than: [direct]
    learned_beats_fixed_interpolation:
      text: Learned interpolation beats fixed interpolation + offset
      better: [interp_only]
      than: [slerp_offset, linear6d_offset]
schedule: {name: dba, augmentation: 2}
