# quick: small arena, 4 drones per map, the `quick` model (width 64, 2 + 2 layers), co-trained on the 9
# training maps; meant to train in about 10 minutes on 2 cores. The drone flies at up to 1 m/s and
# decides at 12 Hz (the controller still runs at 240 Hz), so a 10 m crossing is ~120 decisions.
seed: 1
threads: 2
run:
  dir: runs/quick
model:
  preset: quick
sim:
  physics_hz: 240
  ctrl_hz: 240
  decision_hz: 12
  speed_limit: 1.0
  drones: 4
  arena:
    size: [10.0, 10.0, 3.0]
  episode:
    max_seconds: 25.0
train:
  updates: 30
  checkpoint_every: 5
ppo:
  epochs: 4
  minibatches: 4
