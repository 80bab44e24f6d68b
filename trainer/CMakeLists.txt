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
  model/checkpoint.cpp)
target_include_directories(dtppo_model PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(dtppo_model PUBLIC dtppo_formats dtppo_sim Eigen3::Eigen Threads::Threads PRIVATE dtppo_formats_host dtppo_safetensors nlohmann_json::nlohmann_json)
dtppo_eigen_target(dtppo_model)

# Google Benchmark of the model (not run by ctest): model_train_step next to an Eigen GEMM.
dtppo_add_benchmark(NAME bench_trainer SOURCES bench/bench_trainer.cpp LIBS dtppo_model)
dtppo_eigen_target(bench_trainer)

# The model library (and its benchmark) is compiled for x86-64-v4 (AVX-512) when the build host runs it:
# Eigen's GEMMs, half of a training step, then use 512-bit vectors (quick: 1.4x the AVX2 build,
# docs/TRAINER_MODEL.md), as PyTorch with OpenBLAS does on such a machine (both pick AVX-512 kernels at run
# time). Only this library: the rest of the project (the simulator, the tools) keeps the preset's
# x86-64-v3; the runtime has its own option of the same kind (DTPPO_RUNTIME_MARCH, runtime/CMakeLists.txt). DTPPO_MODEL_MARCH=auto (the default; empty means the same): x86-64-v4 if
# this machine runs it, else the preset's flags; OFF: the preset's flags (binaries that must run on an
# AVX2-only machine, or under valgrind, which has no AVX-512); any other value is passed as -march=.
set(DTPPO_MODEL_MARCH "auto" CACHE STRING "-march= for dtppo_model and bench_trainer (auto | OFF | an -march value)")
dtppo_resolve_march(dtppo_model_march "${DTPPO_MODEL_MARCH}")  # cmake/Dtppo.cmake
if(dtppo_model_march AND NOT dtppo_model_march STREQUAL "OFF")
  message(STATUS "dtppo_model: -march=${dtppo_model_march}")
  target_compile_options(dtppo_model PRIVATE -march=${dtppo_model_march})
  target_compile_options(bench_trainer PRIVATE -march=${dtppo_model_march})
  # GCC 12 also reports a false -Wuninitialized inside avx512fintrin.h at -O2 with the sanitizers (the asan
  # preset); as above, not in our code.
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
    target_compile_options(dtppo_model PRIVATE -Wno-uninitialized)
    target_compile_options(bench_trainer PRIVATE -Wno-uninitialized)
  endif()
else()
  message(STATUS "dtppo_model: the preset's -march")
endif()
