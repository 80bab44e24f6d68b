# mcu: the quick setting (configs/quick.yaml: 6 Hz decisions at up to 1 m/s, random start/goal pairs,
# gamma 0.96) with the `mcu` model (width 32, 2 x 16 heads, 2 + 2 layers, MLP ratio 2), the policy that
# fits an STM32F405 (1 MB flash, 192 KB RAM). per_axis actions and quick's schedule: 400 updates of 2
# epochs, the learning rate held for 60% of them and then annealed to 0.
seed: 1
threads: 2
run:
  dir: runs/mcu
model:
  preset: mcu
sim:
  decision_hz: 6
  speed_limit: 1.0
  action_mapping: per_axis
  drones: 4
  arena:
    size: [10.0, 10.0, 3.0]
  episode:
    max_seconds: 20.0
    random_starts: true
train:
  updates: 400
  checkpoint_every: 5
ppo:
  gamma: 0.96
  epochs: 2
  minibatches: 12
  anneal_from: 0.6
