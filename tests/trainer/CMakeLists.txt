# trainer/model tests: gradient checks (double), float-vs-double, determinism, checkpoints.
dtppo_add_test(NAME test_trainer_layers SOURCES test_layers.cpp LIBS dtppo_model LABELS trainer)
dtppo_eigen_target(test_trainer_layers)
dtppo_add_test(NAME test_trainer_model SOURCES test_model.cpp LIBS dtppo_model LABELS trainer)
dtppo_eigen_target(test_trainer_model)
dtppo_add_test(NAME test_trainer_optim SOURCES test_optim_checkpoint.cpp LIBS dtppo_model dtppo_safetensors LABELS trainer)
dtppo_eigen_target(test_trainer_optim)
# Parity with the runtime (checkpoint -> converter -> blob -> dtppo_rt_step). Needs the full project
# (runtime, formats, converter), so only when those targets exist.
if(TARGET dtppo_convert AND TARGET dtppo_runtime)
  dtppo_add_test(NAME test_trainer_runtime_parity SOURCES test_runtime_parity.cpp
                 LIBS dtppo_model dtppo_convert dtppo_runtime dtppo_safetensors LABELS trainer)
  dtppo_eigen_target(test_trainer_runtime_parity)
endif()
# The model.* config keys map onto ModelConfig (tools/config is part of the full project only).
if(TARGET dtppo_config)
  dtppo_add_test(NAME test_trainer_model_config SOURCES test_model_config.cpp LIBS dtppo_model dtppo_config LABELS trainer)
  dtppo_eigen_target(test_trainer_model_config)
endif()
# The planner baseline (sim/planner.h) flown through eval::evaluate, and a debug tool that splits its
# crashes by kind (not a test).
dtppo_add_test(NAME test_planner_eval SOURCES test_planner_eval.cpp LIBS dtppo_eval LABELS trainer)
add_executable(planner_breakdown planner_breakdown.cpp)
target_link_libraries(planner_breakdown PRIVATE dtppo_eval dtppo_ppo)
dtppo_warnings(planner_breakdown)
