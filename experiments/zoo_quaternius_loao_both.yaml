# Issue 18's leave-one-action-out with both characters in every fold, trained with the shipped
# zoo recipe (experiments/zoo_quaternius.yaml: a head that starts at Blender's own in-betweening,
# spline_blender, residual synthesis, the animator's keys as the training schedule, 3,200 steps) on
# every other action of Male_Casual and Female_Casual, and tested on the held-out action of both
# (data.test_pattern `_Run$` holds out Female_Run and Man_Run, not RunningJump). Validation stays on
# the training clips, as the zoo models train. Prod scores the animator's own keys.
#   ais run experiments/zoo_quaternius_loao_both.yaml scale=medium --jobs 2   # 12 folds x 3 seeds
defaults: zoo_quaternius.yaml
experiment:
  name: zoo_quaternius_loao_both
  seeds: [0]
  scale: quick
  scales:
    quick: []
    medium: ["experiment.seeds=[0,1,2]"]
  baselines: [slerp, spline, spline_blender]
  variants:
    zoo_recipe@Clapping: [data.test_pattern=_Clapping$]
    zoo_recipe@Death: [data.test_pattern=_Death$]
    zoo_recipe@Idle: [data.test_pattern=_Idle$]
    zoo_recipe@Jump: [data.test_pattern=_Jump$]
    zoo_recipe@Punch: [data.test_pattern=_Punch$]
    zoo_recipe@Roll: [data.test_pattern=_Roll$]
    zoo_recipe@Run: [data.test_pattern=_Run$]
    zoo_recipe@RunningJump: [data.test_pattern=_RunningJump$]
    zoo_recipe@Sitting: [data.test_pattern=_Sitting$]
    zoo_recipe@Standing: [data.test_pattern=_Standing$]
    zoo_recipe@SwordSlash: [data.test_pattern=_SwordSlash$]
    zoo_recipe@Walk: [data.test_pattern=_Walk$]
data:
  paths: [../../shared/data/quaternius]
eval:
  sets: [prod, rand]
