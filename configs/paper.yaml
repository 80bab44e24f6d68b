# paper: the DTPPO paper's setting: co-training on the 9 training maps, the paper-size model (d 149,
# 6 x 25 heads, 3 + 3 layers, L 20), gamma 0.99, clip 0.2, lr 5e-4, loss 1/1/0.01/-0.01, 8 drones per map,
# 48 Hz decisions at the gym-pybullet-drones speed limit (0.25 m/s), a 20 x 20 x 5 m arena.
seed: 1
threads: 2
run:
  dir: runs/paper
model:
  preset: paper
sim:
  decision_hz: 48
  speed_limit: 0.25
  drones: 8
  arena:
    size: [20.0, 20.0, 5.0]
  episode:
    max_seconds: 120.0
train:
  updates: 2000
  checkpoint_every: 10
