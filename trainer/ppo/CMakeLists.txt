# trainer/ppo: PPO. dtppo_ppo_core holds the pieces that need no model or sim
# (GAE, the clipped objective and its gradient, running statistics);
# dtppo_ppo is the co-training loop over the sim's batched envs.
add_library(dtppo_ppo_core gae.cpp running_stats.cpp ppo_loss.cpp)
target_include_directories(dtppo_ppo_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
dtppo_warnings(dtppo_ppo_core)

add_library(dtppo_ppo rollout_storage.cpp planner_teacher.cpp checkpoint_meta.cpp ppo_trainer.cpp)
target_link_libraries(dtppo_ppo PUBLIC dtppo_ppo_core dtppo_model dtppo_sim dtppo_policy
                      PRIVATE dtppo_safetensors nlohmann_json::nlohmann_json)
dtppo_warnings(dtppo_ppo)
