# MARDPG baseline at the quick setting (docs/BASELINES.md): MADDPG with a recurrent actor (the gru_temporal
# encoder: a GRU over the model's 20-step window, the network the runtime flies) and a recurrent
# centralized critic (a GRU over the ego's joint inputs), trained on replayed episode chunks with
# truncated backpropagation through time. Use with the quick setting, so the sim, the maps, ppo.gamma and
# the env-step budget (400 updates x 9 maps x 4 drones x 120 decisions) are quick's:
#   dtppo train --config configs/quick.yaml --config configs/baselines/mardpg_quick.yaml
# The maddpg.* keys (learning rates, tau, noise, warm-up, ...) apply as to MADDPG; mardpg.* are the
# recurrent ones (chunk_len, burn_in, batch_chunks, grad_every, critic_hidden; defaults and sources in
# trainer/ddpg/ddpg_def.h). Here, as in maddpg_quick.yaml: the actor head's init gain of quick's PPO.
algo: mardpg
run:
  dir: runs/mardpg_quick
model:
  encoder: gru_temporal
maddpg:
  policy_head_gain: 1.0
