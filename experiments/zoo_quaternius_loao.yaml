# How the shipped Quaternius zoo recipe (experiments/zoo_quaternius.yaml) does on actions it never
# saw: leave-one-action-out on one character (Male_Casual), each fold trained exactly as the zoo
# model is (every other action, 3,200 steps, validation on the training clips), and tested on the
# held-out action's animator keys beside Blender's own in-betweening (spline_blender). The zoo
# models train on all 12 actions; this says what to expect of them on a 13th.
#   ais run experiments/zoo_quaternius_loao.yaml --jobs 2
defaults: zoo_quaternius.yaml
experiment:
  name: zoo_quaternius_loao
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
eval:
  sets: [prod, rand]
