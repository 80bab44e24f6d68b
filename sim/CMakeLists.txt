# sim/: quadrotor dynamics, controller, maps, collision, sensing, reward, multi-drone env.
# Bit-for-bit results matter (golden comparisons, determinism across thread
# counts), so no FMA contraction: the rounding is the one the source states.
add_library(dtppo_sim STATIC
  bullet_rotation.cpp quad_dynamics.cpp dsl_pid_control.cpp quad_flight.cpp flight_trace.cpp
  obstacle.cpp map_generator.cpp map_presets.cpp occupancy_grid.cpp path_check.cpp planner.cpp collision_world.cpp
  world_model.cpp env_step.cpp thread_pool.cpp batched_env.cpp range_shield.cpp)
target_include_directories(dtppo_sim PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(dtppo_sim PUBLIC dtppo_formats Eigen3::Eigen Threads::Threads PRIVATE box2d::box2d PkgConfig::CCD)
target_compile_options(dtppo_sim PRIVATE -ffp-contract=off)
dtppo_warnings(dtppo_sim)

dtppo_add_benchmark(NAME bench_sim SOURCES bench/bench_sim.cpp LIBS dtppo_sim)
