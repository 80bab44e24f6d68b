# trainer/ppo: the PPO algorithm pieces that need no model or sim (GAE, the
# clipped objective and its gradient, running normaliser statistics).
add_library(dtppo_ppo_core gae.cpp running_stats.cpp ppo_loss.cpp)
target_include_directories(dtppo_ppo_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
dtppo_warnings(dtppo_ppo_core)
