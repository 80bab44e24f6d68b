# The stage arrows of docs/ARCHITECTURE.md over the include graph: fails when a stage includes a
# header of a stage it must not. The second test runs the same check on a tree with one wrong-way
# include (violation/: sim/ including trainer/) and must fail, so the check cannot pass vacuously.
add_test(NAME arch.stage_arrows
  COMMAND ${CMAKE_COMMAND} -DROOT=${CMAKE_SOURCE_DIR} -P ${CMAKE_CURRENT_SOURCE_DIR}/check_stage_arrows.cmake)
add_test(NAME arch.stage_arrows_catch_a_wrong_way_include
  COMMAND ${CMAKE_COMMAND} -DROOT=${CMAKE_CURRENT_SOURCE_DIR}/violation
          -P ${CMAKE_CURRENT_SOURCE_DIR}/check_stage_arrows.cmake)
set_tests_properties(arch.stage_arrows_catch_a_wrong_way_include PROPERTIES
                     PASS_REGULAR_EXPRESSION "stage arrow not allowed: sim/points_up.h")
