# Distributed training under mpiexec (only with MPI, trainer/dist). The tests run under
# `mpiexec -n 2` (the trainer test) or spawn it (the CLI test). Open MPI refuses root without
# OMPI_ALLOW_RUN_AS_ROOT(_CONFIRM) and more ranks than cores without oversubscription: both are allowed
# here through the environment, which other MPIs ignore. Two ranks each: PROCESSORS 2 keeps ctest -j2
# from running another test beside them.
set(dtppo_mpi_test_env
    OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_rmaps_base_oversubscribe=1)

add_executable(test_dist_trainer test_dist_trainer.cpp)
dtppo_warnings(test_dist_trainer)
target_link_libraries(test_dist_trainer PRIVATE dtppo_mpi GTest::gtest)
add_test(NAME dist.trainer_2_ranks
         COMMAND ${MPIEXEC_EXECUTABLE} ${MPIEXEC_NUMPROC_FLAG} 2 ${MPIEXEC_PREFLAGS}
                 $<TARGET_FILE:test_dist_trainer> ${MPIEXEC_POSTFLAGS})
set_tests_properties(dist.trainer_2_ranks PROPERTIES ENVIRONMENT "${dtppo_mpi_test_env}" TIMEOUT 300 PROCESSORS 2
                     LABELS dist)

add_executable(test_dist_cli test_dist_cli.cpp)
dtppo_warnings(test_dist_cli)
target_link_libraries(test_dist_cli PRIVATE dtppo_model GTest::gtest GTest::gtest_main)
target_compile_definitions(test_dist_cli PRIVATE DTPPO_BIN_DIR="${CMAKE_BINARY_DIR}/bin"
                                                 MPIEXEC="${MPIEXEC_EXECUTABLE}")
add_dependencies(test_dist_cli dtppo)
# One ctest per test (gtest_discover_tests would mangle the environment list).
foreach(t KilledRankEndsTheJobAndTheRunResumes BadInputIsOneLineExitTwoAndWritesNothing)
  add_test(NAME DistCli.${t} COMMAND test_dist_cli --gtest_filter=DistCli.${t})
  set_tests_properties(DistCli.${t} PROPERTIES ENVIRONMENT "${dtppo_mpi_test_env}" TIMEOUT 300 PROCESSORS 2 LABELS dist)
endforeach()
