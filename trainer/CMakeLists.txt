# trainer/: model forward/backward, optimizer, PPO, rollouts, evaluation, tuning.
#   model/  the Dual-T model, its layers (forward + backward), the parameter table, Adam, checkpoints.
# (ppo/ and the rest of the trainer add their own libraries here and link dtppo_model.)

# GCC 12 reports a false -Wmaybe-uninitialized inside avx512fintrin.h when Eigen is built with
# -march=native on AVX-512 machines; it is not in our code, so Eigen users in trainer/ turn it off.
function(dtppo_eigen_target target)
  dtppo_warnings(${target})
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    target_compile_options(${target} PRIVATE -Wno-maybe-uninitialized)
  endif()
endfunction()

add_library(dtppo_model
  model/model_config.cpp
  model/param_table.cpp
  model/model.cpp
  model/optimizer.cpp
  model/checkpoint.cpp
  model/thread_pool.cpp)
target_include_directories(dtppo_model PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(dtppo_model PUBLIC Eigen3::Eigen Threads::Threads PRIVATE dtppo_safetensors nlohmann_json::nlohmann_json)
dtppo_eigen_target(dtppo_model)

# Google Benchmark of the model (not run by ctest): model_train_step next to an Eigen GEMM.
dtppo_add_benchmark(NAME bench_trainer SOURCES bench/bench_trainer.cpp LIBS dtppo_model)
dtppo_eigen_target(bench_trainer)

# Opt-in: compile the model library (and its benchmark) for a newer instruction set than the preset's
# x86-64-v3 (which keeps every binary runnable under valgrind), e.g. -DDTPPO_MODEL_MARCH=native on an
# AVX-512 machine: Eigen's GEMMs then use 512-bit vectors (docs/TRAINER_MODEL.md, Speed). Every binary
# that links dtppo_model then needs that instruction set.
set(DTPPO_MODEL_MARCH "" CACHE STRING "-march= for dtppo_model and bench_trainer (empty: the preset's flags)")
if(DTPPO_MODEL_MARCH)
  target_compile_options(dtppo_model PRIVATE -march=${DTPPO_MODEL_MARCH})
  target_compile_options(bench_trainer PRIVATE -march=${DTPPO_MODEL_MARCH})
endif()
