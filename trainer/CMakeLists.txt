# trainer/: model forward/backward, optimizer, PPO, rollouts, evaluation, tuning.
