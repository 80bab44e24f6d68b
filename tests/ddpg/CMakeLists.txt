# trainer/ddpg: MADDPG's gradients, replay buffer, Polyak averaging, resume; its CLI (runs the binary).
dtppo_add_test(NAME test_ddpg SOURCES test_ddpg.cpp LIBS dtppo_ddpg dtppo_safetensors LABELS trainer)
dtppo_eigen_target(test_ddpg)
dtppo_add_test(NAME test_mardpg SOURCES test_mardpg.cpp LIBS dtppo_ddpg dtppo_safetensors LABELS trainer)
dtppo_eigen_target(test_mardpg)
dtppo_add_test(NAME test_ddpg_cli SOURCES test_ddpg_cli.cpp LIBS dtppo_model dtppo_safetensors)
add_dependencies(test_ddpg_cli dtppo)
dtppo_add_test(NAME test_mardpg_cli SOURCES test_mardpg_cli.cpp LIBS dtppo_model dtppo_safetensors)
add_dependencies(test_mardpg_cli dtppo fw_host)
