dtppo_add_test(NAME test_cli SOURCES test_cli.cpp LIBS)
add_dependencies(test_cli dtppo)
