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
# The learner's memory is bounded: a rollout is 72 drones x 5760 decisions = 414,720 samples, and its 4
# default minibatches of 103,680 samples would need ~95 GiB for the forward cache. Chunks of 480 steps
# (10 s) in batches of at most 4,800 samples (~5 GiB; `dtppo train` prints its estimate) give 87
# minibatches per epoch instead of 4 (docs/RUNS.md, "Bounded memory").
ppo:
  chunk_steps: 480
  minibatch_samples: 4800
