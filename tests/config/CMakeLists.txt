dtppo_add_test(NAME test_config SOURCES test_config.cpp LIBS dtppo_config)
