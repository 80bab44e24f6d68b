# trainer/model tests: gradient checks (double), float-vs-double, determinism, checkpoints.
dtppo_add_test(NAME test_trainer_layers SOURCES test_layers.cpp LIBS dtppo_model LABELS trainer)
dtppo_eigen_target(test_trainer_layers)
dtppo_add_test(NAME test_trainer_model SOURCES test_model.cpp LIBS dtppo_model LABELS trainer)
dtppo_eigen_target(test_trainer_model)
dtppo_add_test(NAME test_trainer_optim SOURCES test_optim_checkpoint.cpp LIBS dtppo_model dtppo_safetensors LABELS trainer)
dtppo_eigen_target(test_trainer_optim)
