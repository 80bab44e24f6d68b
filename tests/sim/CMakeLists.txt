# tests/sim: the simulator (golden physics, maps, collisions, sensing, env, determinism).
dtppo_add_test(NAME test_sim_golden SOURCES test_golden_gpd.cpp LIBS dtppo_sim LABELS sim)
dtppo_add_test(NAME test_sim_maps SOURCES test_maps.cpp LIBS dtppo_sim LABELS sim)
