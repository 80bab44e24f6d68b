# mcu: the quick setting (configs/quick.yaml: 6 Hz decisions at up to 1 m/s, random start/goal pairs,
# gamma 0.96, crash semantics in training and imitation of the privileged planner for the whole run)
# with the `mcu` model (width 32, 2 x 16 heads, 2 + 2 layers, MLP ratio 2), the policy that fits an
# STM32F405 (1 MB flash, 192 KB RAM). per_axis actions and quick's schedule: 400 updates of 2 epochs,
# the learning rate held for 60% of them and then annealed to 0. Keep the keys below the model in step
# with configs/quick.yaml, which explains each of them.
seed: 1
threads: 2
run:
  dir: runs/mcu
model:
  preset: mcu
sim:
  physics_hz: 240
  ctrl_hz: 240
  decision_hz: 6
  speed_limit: 1.0
  action_mapping: per_axis
  drones: 4
  arena:
    size: [10.0, 10.0, 3.0]
  episode:
    max_seconds: 20.0
    random_starts: true
  collision:
    response: terminate
  sensing:
    ray_tilt: 15.0
  shield:
    enabled: true
    face_tolerance: 0.001
    circle_tolerance: 0.001
train:
  updates: 400
  checkpoint_every: 5
ppo:
  gamma: 0.96
  epochs: 2
  minibatches: 12
  anneal_from: 0.6
  imitation_coef: 5.0
  imitation_until: 1.0
  teacher_field: true
  init_log_std: -2.0
  policy_head_gain: 1.0
