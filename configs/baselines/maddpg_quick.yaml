# MADDPG baseline at the quick setting (docs/BASELINES.md): the MAPPO-style MLP encoder as the shared
# deterministic actor, a centralized critic over the 4 drones of each env, replay, target networks.
# Use with the quick setting, so the sim (range shield, crash semantics, 6 Hz), the maps, ppo.gamma and
# the env-step budget (400 updates x 9 maps x 4 drones x 120 decisions = 1,728,000, as quick's PPO) are
# the same:
#   dtppo train --config configs/quick.yaml --config configs/baselines/maddpg_quick.yaml
# Every maddpg.* default and its source: trainer/ddpg/ddpg_def.h. Here: the actor head's init gain of
# quick's PPO (ppo.policy_head_gain: 1). Imitation of quick's goal-field teacher (the equal-recipe
# comparison): add --set maddpg.imitation_coef=5 (quick's ppo.imitation_coef).
algo: maddpg
run:
  dir: runs/maddpg_quick
model:
  encoder: mlp
maddpg:
  policy_head_gain: 1.0
