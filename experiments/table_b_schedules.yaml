# Table (b) of the paper: AIS-BiLSTM trained with different keypose schedules (DBA, DBA with
# augmentation levels 1/2/3, random with masked ratios r = 0.8/0.9/0.95).
#   ais run experiments/table_b_schedules.yaml scale=quick            # one seed, a smoke test (< 10 min on 2 cores)
#   ais run experiments/table_b_schedules.yaml scale=medium --jobs 2   # 3 seeds, 21 held-out clips (results/table_b_schedules-medium.md)
#   ais run experiments/table_b_schedules.yaml scale=paper --jobs 4
defaults: base.yaml
experiment:
  name: table_b_schedules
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
    dba: [schedule.name=dba, schedule.augmentation=0]
    dba_aug1: [schedule.name=dba, schedule.augmentation=1]
    dba_aug2: [schedule.name=dba, schedule.augmentation=2]
    dba_aug3: [schedule.name=dba, schedule.augmentation=3]
    random_0.8: [schedule.name=random, schedule.ratio=0.8]
    random_0.9: [schedule.name=random, schedule.ratio=0.9]
    random_0.95: [schedule.name=random, schedule.ratio=0.95]
    # Not a row of the paper: r = 0.8 with relu in the head's MLPs, where the alpha MLP died (every
    # hidden unit inactive, alpha constant), the "r = 0.8 cliff" (docs/models.md).
    random_0.8_relu: [schedule.name=random, schedule.ratio=0.8, model.head.mlp.activation=relu]
  # The paper's claims (Table b), each checked by a paired bootstrap over seeds x held-out sequences.
  claims:
    dba_best_on_algo:
      text: DBA-based training is best on Algo
      better: [dba]
      than: [random_0.8, random_0.9, random_0.95]
      sets: [algo]
    random_0.9_best_on_rand:
      text: Random r = 0.9 is best on Rand
      better: [random_0.9]
      than: [dba, dba_aug1, dba_aug2, dba_aug3, random_0.8, random_0.95]
      sets: [rand]
    dba_aug2_best_on_prod:
      text: DBA + augmentation level 2 is best on Prod
      better: [dba_aug2]
      than: [dba, dba_aug1, dba_aug3, random_0.8, random_0.9, random_0.95]
      sets: [prod]
model:
  head: {name: ais}
