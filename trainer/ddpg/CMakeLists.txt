# trainer/ddpg: the MADDPG baseline (docs/BASELINES.md): centralized critic, replay buffer, target networks,
# over the model of trainer/model as the shared actor and the PPO trainer's envs, teacher and checkpoints.
add_library(dtppo_ddpg replay_buffer.cpp ddpg_trainer.cpp)
target_include_directories(dtppo_ddpg PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(dtppo_ddpg PUBLIC dtppo_ppo dtppo_model dtppo_sim
                      PRIVATE dtppo_safetensors nlohmann_json::nlohmann_json)
dtppo_warnings(dtppo_ddpg)
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  target_compile_options(dtppo_ddpg PRIVATE -Wno-maybe-uninitialized)
endif()
# The critic's GEMMs and the layers.h templates it shares with dtppo_model: the same instruction set as
# dtppo_model (trainer/CMakeLists.txt, DTPPO_MODEL_MARCH), so both instantiate the same code.
dtppo_resolve_march(dtppo_ddpg_march "${DTPPO_MODEL_MARCH}")
if(dtppo_ddpg_march AND NOT dtppo_ddpg_march STREQUAL "OFF")
  target_compile_options(dtppo_ddpg PRIVATE -march=${dtppo_ddpg_march})
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
    target_compile_options(dtppo_ddpg PRIVATE -Wno-uninitialized)
  endif()
endif()
