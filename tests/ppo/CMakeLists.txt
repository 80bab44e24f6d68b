dtppo_add_test(NAME test_ppo_core SOURCES test_gae.cpp test_running_stats.cpp test_ppo_loss.cpp LIBS dtppo_ppo_core)
dtppo_add_test(NAME test_ppo_trainer SOURCES test_trainer.cpp LIBS dtppo_ppo)
