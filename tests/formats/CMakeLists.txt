dtppo_add_test(NAME test_formats_blob SOURCES test_blob.cpp LIBS dtppo_formats_host)
