# trainer/dist: the trainer's Collective over MPI (data-parallel `mpiexec -n N dtppo train`,
# docs/DISTRIBUTED.md). Built only when find_package(MPI) found an MPI with C++ support.
add_library(dtppo_mpi mpi_collective.cpp)
target_include_directories(dtppo_mpi PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(dtppo_mpi PUBLIC dtppo_ppo MPI::MPI_CXX)
dtppo_warnings(dtppo_mpi)
