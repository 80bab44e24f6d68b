dtppo_add_test(NAME test_runtime_parity SOURCES test_parity.cpp
               LIBS dtppo_runtime dtppo_formats_host dtppo_reference_model)
