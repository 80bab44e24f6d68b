# tests/sim: the simulator (golden physics, maps, collisions, sensing, env, determinism).
dtppo_add_test(NAME test_sim_golden SOURCES test_golden_gpd.cpp LIBS dtppo_sim LABELS sim)
dtppo_add_test(NAME test_sim_maps SOURCES test_maps.cpp LIBS dtppo_sim LABELS sim)
dtppo_add_test(NAME test_sim_collision SOURCES test_collision.cpp LIBS dtppo_sim LABELS sim)
dtppo_add_test(NAME test_sim_env SOURCES test_env.cpp LIBS dtppo_sim LABELS sim)
dtppo_add_test(NAME test_sim_alloc SOURCES test_alloc.cpp LIBS dtppo_sim LABELS sim)
dtppo_add_test(NAME test_sim_determinism SOURCES test_determinism.cpp LIBS dtppo_sim LABELS sim)
dtppo_add_test(NAME test_sim_cli SOURCES test_sim_cli.cpp LIBS dtppo_sim LABELS sim)
add_dependencies(test_sim_cli dtppo)
