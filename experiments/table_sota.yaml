# The paper's comparison with the state of the art: AIS-BiLSTM against Δ-Interpolator, CITL and
# CondMDI (and the classical SLERP and spline), retrained on the same data with the same
# preprocessing and loss (uncertainty-weighted L1), each with its own original training schedule:
# DBA + augmentation level 2 (AIS-BiLSTM), a keypose every 5 frames (Δ-Interpolator), random
# keyframes (CITL, CondMDI). Left: the Algo, Rand and Prod sets of the generated production-style
# data. Right: the LaFAN1 protocol (gaps 5/15/30/45), where every model is trained with the
# benchmark's random schedule (variants "<row>@lafan1"); CondMDI is not run there (as in the paper).
#   ais run experiments/table_sota.yaml scale=quick     # ~15-20 min on 2 shared cores
#   ais run experiments/table_sota.yaml scale=medium --jobs 2   # 3 seeds, 21 held-out clips
#   ais run experiments/table_sota.yaml scale=paper --jobs 4
#   ais run experiments/table_sota.yaml variants=tuned  # with the tuned configurations (docs/tuning.md)
# Model sizes per scale: docs/baselines.md (the same values as model_*_{quick,paper}.yaml).
defaults: base.yaml
experiment:
  name: table_sota
  seeds: [0]
  scale: quick
  scales:
    quick: [train.steps=600, train.val_every=200, train.threads=1,
            model.encoder.delta_interpolator.width=64, model.encoder.delta_interpolator.blocks=2,
            model.encoder.delta_interpolator.heads=4, model.encoder.delta_interpolator.dropout=0.1,
            model.encoder.delta_interpolator.embedding_dim=16, model.encoder.delta_interpolator.table_size=64,
            model.encoder.citl.width=64, model.encoder.citl.heads=4, model.encoder.citl.encoder_layers=1,
            model.encoder.citl.generator_layers=1, model.encoder.citl.decoder_layers=1,
            model.encoder.citl.feedforward=128, model.encoder.citl.max_distance=64,
            model.head.condmdi.width=32, "model.head.condmdi.multipliers=[1, 2, 2]", model.head.condmdi.groups=8,
            model.head.condmdi.sampler=ddim, model.head.condmdi.sample_steps=20]
    # The generated data of Table (a)'s medium scale (21 held-out clips), 3 seeds, 10x quick's steps
    # with the quick sizes; one torch thread per run for --jobs 2.
    medium: ["experiment.seeds=[0,1,2]", data.generator.hours=1.5, data.test_fraction=0.1,
             train.steps=6000, train.val_every=500, train.threads=1,
             model.encoder.bilstm.hidden=96, model.head.mlp.width=96,
             model.encoder.delta_interpolator.width=64, model.encoder.delta_interpolator.blocks=2,
             model.encoder.delta_interpolator.heads=4, model.encoder.delta_interpolator.dropout=0.1,
             model.encoder.delta_interpolator.embedding_dim=16, model.encoder.delta_interpolator.table_size=64,
             model.encoder.citl.width=64, model.encoder.citl.heads=4, model.encoder.citl.encoder_layers=1,
             model.encoder.citl.generator_layers=1, model.encoder.citl.decoder_layers=1,
             model.encoder.citl.feedforward=128, model.encoder.citl.max_distance=64,
             model.head.condmdi.width=32, "model.head.condmdi.multipliers=[1, 2, 2]", model.head.condmdi.groups=8,
             model.head.condmdi.sampler=ddim, model.head.condmdi.sample_steps=20]
    paper: [data.generator.hours=8.5, data.generator.pose_dim=596, data.window=224, data.eval_window=224,
            data.eval_stride=224, model.encoder.bilstm.hidden=256, model.head.mlp.width=256,
            train.steps=100000, train.val_every=2000, train.optim.lr=0.001, train.workers=4,
            model.head.condmdi.sampler=ddpm, model.head.condmdi.sample_steps=1000]
  variants:
    ais_bilstm: [model.head.name=ais, schedule.name=dba, schedule.augmentation=2]
    delta_interpolator: [model.encoder.name=delta_interpolator, model.head.name=slerp_offset,
                                model.head.mlp.depth=1, schedule.name=uniform, schedule.interval=5,
                                schedule.augmentation=0]
    # CITL re-centres every sequence on its mean keyframe root (model.recentre, docs/baselines.md).
    citl: [model.encoder.name=citl, model.head.name=direct, model.head.mlp.depth=1, model.recentre=true,
                 schedule.name=random, schedule.ratio=0.85, schedule.augmentation=0]
    condmdi: [model.encoder.name=identity, model.head.name=condmdi, schedule.name=random,
              schedule.ratio=0.9, schedule.augmentation=0]
    # LaFAN1: subjects 1-4 to train, subject 5 to test, 65-frame windows, random keyposes (r = 0.8),
    # as the paper trains every model there. The benchmark's own layout (`transition`, gaps 5-45,
    # uniform or P(n) ∝ 1/n) was tried for all three rows and is worse overall: CITL then loses to
    # Zero-V at gap 5 instead of on NPSS at gaps 30/45, and AIS-BiLSTM falls behind SLERP
    # (docs/baselines.md, results/table_sota-medium-lafan1_{uniform,inverse}_gaps.md). So is
    # `random_gap` for CITL (r = 0.8, and in half the windows one gap, with random or dense
    # context): it still loses NPSS to Zero-V at gaps 30 and 45, and now at gap 5 too
    # (results/table_sota-medium-lafan1_random_gap{,_dense}.md).
    ais_bilstm@lafan1: [model.head.name=ais, "data.source=files",
                        "data.paths=[../../shared/data/lafan1]", data.test_pattern=subject5,
                        data.window=65, data.eval_window=65, data.eval_stride=40, "eval.sets=[lafan1]",
                        schedule.name=random, schedule.ratio=0.8, schedule.augmentation=0]
    delta_interpolator@lafan1: [model.encoder.name=delta_interpolator, model.head.name=slerp_offset,
                                model.head.mlp.depth=1, "data.source=files",
                                "data.paths=[../../shared/data/lafan1]", data.test_pattern=subject5,
                                data.window=65, data.eval_window=65, data.eval_stride=40, "eval.sets=[lafan1]",
                                schedule.name=random, schedule.ratio=0.8, schedule.augmentation=0]
    # On LaFAN1 CITL also gets the original's global-position loss (the FK loss; docs/baselines.md),
    # and at medium a token of width 128, as wide as LaFAN1's pose (D = 135; the original's 512 is
    # wider than its 154 input numbers per frame), not the quick sizes' 64 (docs/baselines.md).
    # Its keys (issue 19): r = 0.8 random keys in half the windows; in the other half the LaFAN1
    # queries' layout, dense context, one gap of 5-45 frames (P(n) ∝ 1/n) and the sequence ending
    # at the gap's target (`truncate`). With the random keys alone its long transitions invent
    # motion and lose NPSS to Zero-V at gaps 30 and 45; with the queries' layout alone it loses
    # gap 5. At medium it trains 12,000 steps: 6,000 and 9,000 were measured, and every LaFAN1
    # score improved between them (docs/baselines.md).
    citl@lafan1: [model.encoder.name=citl, model.head.name=direct, model.head.mlp.depth=1, model.recentre=true,
                  train.fk_loss_weight=0.1,
                  "medium:model.encoder.citl.width=128", "medium:model.encoder.citl.feedforward=256",
                  "medium:train.steps=12000",
                  "data.source=files", "data.paths=[../../shared/data/lafan1]", data.test_pattern=subject5,
                  data.window=65, data.eval_window=65, data.eval_stride=40, "eval.sets=[lafan1]",
                  schedule.name=random_gap, schedule.ratio=0.8, schedule.random_gap.probability=0.5,
                  schedule.random_gap.min_gap=5, schedule.random_gap.max_gap=45,
                  schedule.random_gap.weighting=inverse, schedule.random_gap.dense_context=true,
                  schedule.random_gap.truncate=true, schedule.augmentation=0]
  # Zero-V (hold the last keypose) on every set: a learned model must at least beat it (issue 19).
  baselines: [zero_velocity, slerp, spline]
  # `variants=tuned`: the four keyframe-set rows with the configurations `ais tune` found
  # (tune_sota.yaml, tune_ais.yaml; the paper's fair-tuning protocol, docs/tuning.md).
  variant_sets:
    tuned: ["../results/tune_sota-{scale}-tune/best.yaml", "../results/tune_ais-{scale}-tune/best.yaml"]
  # The paper's claim (SOTA table), checked by a paired bootstrap over seeds x held-out sequences.
  claims:
    ais_beats_sota:
      text: AIS-BiLSTM beats Δ-Interpolator, CITL and CondMDI on the keyframe sets
      better: [ais_bilstm]
      than: [delta_interpolator, citl, condmdi]
