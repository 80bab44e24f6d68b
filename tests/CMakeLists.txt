# tests/: unit, parity, golden, HIL-style and cross-target tests. One folder per stage.
add_subdirectory(config)
add_subdirectory(cli)
add_subdirectory(freestanding)
add_subdirectory(safetensors)
add_subdirectory(sim)
add_subdirectory(ppo)
add_subdirectory(tune)
