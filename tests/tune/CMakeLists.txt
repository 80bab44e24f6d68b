dtppo_add_test(NAME test_sysid SOURCES test_sysid.cpp LIBS dtppo_tune)
