dtppo_add_test(NAME test_formats_blob SOURCES test_blob.cpp LIBS dtppo_formats_host)
dtppo_add_test(NAME test_formats_convert SOURCES test_convert.cpp
               LIBS dtppo_convert dtppo_reference_model)
add_dependencies(test_formats_convert dtppo)
