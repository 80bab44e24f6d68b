cmake_minimum_required(VERSION 3.25)
project(dtppo VERSION 0.1.0 LANGUAGES C CXX)

# One CMake project, one folder per pipeline stage (see docs/ARCHITECTURE.md).
# Cross presets set DTPPO_TARGET_ONLY: they build only what runs on flight hardware
# (the formats reader, the runtime and the firmware port).
option(DTPPO_TARGET_ONLY "Build only the on-target parts (cross presets)" OFF)
option(DTPPO_FUZZ "Build libFuzzer targets (needs clang)" OFF)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

# Every executable of a build lands in build/<preset>/bin.
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)

list(APPEND CMAKE_MODULE_PATH ${CMAKE_SOURCE_DIR}/cmake)
include(Dtppo)

# Freestanding parts: no dependencies at all.
add_subdirectory(formats)
add_subdirectory(runtime)
add_subdirectory(firmware_port)

if(NOT DTPPO_TARGET_ONLY)
  find_package(Eigen3 3.4 REQUIRED NO_MODULE)
  find_package(Ceres REQUIRED)
  # Debian's Ceres package config imports the static libceres.a, built for baseline x86-64. Its objects
  # carry their own copies of Eigen's inline heap functions (Eigen::internal::aligned_malloc: plain
  # malloc, 16-byte blocks), and a static link keeps whichever copy it meets first for every out-of-line
  # call of the executable, ours included (our code assumes 32- or 64-byte blocks and frees them as such).
  # The shared library keeps its copies to itself. tests/cli/test_eigen_heap.cpp checks the result.
  get_target_property(_ceres_configs Ceres::ceres IMPORTED_CONFIGURATIONS)
  foreach(_cfg IN LISTS _ceres_configs)
    get_target_property(_ceres_lib Ceres::ceres IMPORTED_LOCATION_${_cfg})
    string(REGEX REPLACE "\\.a$" ".so" _ceres_so "${_ceres_lib}")
    if(_ceres_lib MATCHES "\\.a$" AND EXISTS "${_ceres_so}")
      set_target_properties(Ceres::ceres PROPERTIES IMPORTED_LOCATION_${_cfg} "${_ceres_so}")
      message(STATUS "dtppo: Ceres from ${_ceres_so} (the shared library, not ${_ceres_lib})")
    endif()
  endforeach()
  find_package(NLopt REQUIRED)
  find_package(box2d REQUIRED)
  find_package(PkgConfig REQUIRED)
  pkg_check_modules(CCD REQUIRED IMPORTED_TARGET ccd)
  find_package(CLI11 REQUIRED)
  find_package(yaml-cpp REQUIRED)
  find_package(nlohmann_json 3 REQUIRED)
  find_package(Threads REQUIRED)
  find_package(GTest REQUIRED)
  find_package(benchmark REQUIRED)
  # Optional: MPI for data-parallel training (`mpiexec -n N dtppo train`, docs/DISTRIBUTED.md). Without
  # it everything else builds and `dtppo train` under mpiexec says MPI support is not built.
  option(DTPPO_MPI "Build distributed training when an MPI with C++ support is found" ON)
  if(DTPPO_MPI)
    find_package(MPI COMPONENTS CXX)
  endif()
  if(MPI_CXX_FOUND)
    message(STATUS "dtppo: distributed training with MPI ${MPI_CXX_VERSION} (${MPIEXEC_EXECUTABLE})")
  else()
    message(STATUS "dtppo: no MPI (install libopenmpi-dev for distributed training)")
  endif()

  add_subdirectory(formats/safetensors)
  add_subdirectory(convert)
  add_subdirectory(sim)
  add_subdirectory(trainer)
  add_subdirectory(trainer/policy)
  add_subdirectory(trainer/ppo)
  add_subdirectory(trainer/ddpg)
  if(MPI_CXX_FOUND)
    add_subdirectory(trainer/dist)
  endif()
  add_subdirectory(eval)
  add_subdirectory(tune)
  add_subdirectory(tools)

  enable_testing()
  include(GoogleTest)
  add_subdirectory(tests)
  # The Python module (pybind11-dev); skipped with a status message when pybind11 is missing.
  add_subdirectory(python)
endif()
include(DtppoInstall)  # cmake --install: the runtime package, host tools (component tools)
