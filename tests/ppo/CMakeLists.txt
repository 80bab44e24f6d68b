dtppo_add_test(NAME test_ppo_core SOURCES test_gae.cpp test_running_stats.cpp test_ppo_loss.cpp test_shard.cpp
               LIBS dtppo_ppo_core)
dtppo_add_test(NAME test_ppo_trainer SOURCES test_trainer.cpp LIBS dtppo_ppo)
dtppo_add_test(NAME test_train_cli SOURCES test_train_cli.cpp LIBS dtppo_model nlohmann_json::nlohmann_json)
add_dependencies(test_train_cli dtppo fw_host)
# The obstacle-avoidance options: the planner teacher, imitation, the crash curriculum (runs the binary).
dtppo_add_test(NAME test_obstacle_recipes SOURCES test_obstacle_recipes.cpp
               LIBS dtppo_ppo dtppo_safetensors nlohmann_json::nlohmann_json)
add_dependencies(test_obstacle_recipes dtppo)
