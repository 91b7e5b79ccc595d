# Table (b) of the paper: AIS-BiLSTM trained with different keypose schedules (DBA, DBA with
# augmentation levels 1/2/3, random with masked ratios r = 0.8/0.9/0.95).
#   ais run experiments/table_b_schedules.yaml scale=quick            # ~25 min on 2 cores
#   ais run experiments/table_b_schedules.yaml scale=paper --jobs 4
defaults: base.yaml
experiment:
  name: table_b_schedules
  seeds: [0]
  scale: quick
  scales:
    quick: []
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
model:
  head: {name: ais}
