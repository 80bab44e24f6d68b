# python/: the `dtppo` Python module (pybind11). Glue only: every call goes to the libraries the CLI uses
# (the config loader, sim, runtime, checkpoints, the converter); no simulation logic lives here.
# Import it with PYTHONPATH=build/<preset>/python (docs/PYTHON.md).
#
# Debian's interpreter is the one with python3-numpy / python3-torch / python3-pytest: prefer it over
# whatever `python3` comes first in PATH (pyenv, venvs); -DPython_EXECUTABLE=... picks another.

# A sanitizer build's module could only be imported with the sanitizer runtime preloaded into Python.
if(CMAKE_CXX_FLAGS MATCHES "-fsanitize")
  message(STATUS "sanitizer flags: the dtppo Python module is not built in this preset")
  return()
endif()
if(NOT DEFINED Python_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python_EXECUTABLE /usr/bin/python3)
endif()
set(PYBIND11_FINDPYTHON ON)
find_package(pybind11 CONFIG QUIET)
if(NOT pybind11_FOUND)
  message(STATUS "pybind11 not found: the dtppo Python module is not built (install pybind11-dev, "
                 "python3-dev, python3-numpy; tools/packages.txt)")
  return()
endif()
message(STATUS "dtppo Python module: ${Python_EXECUTABLE} (${Python_VERSION}), pybind11 ${pybind11_VERSION}")

set(dtppo_py_dir ${CMAKE_BINARY_DIR}/python)

# The module's static libraries go into a shared object: position-independent code for them (and only them).
set(dtppo_py_libs dtppo_sim dtppo_config dtppo_cli_core dtppo_policy dtppo_model dtppo_runtime dtppo_formats
                  dtppo_formats_host dtppo_convert dtppo_safetensors)
# -fno-semantic-interposition keeps GCC's inlining what it is without -fPIC (these libraries are linked
# statically everywhere, nothing interposes their symbols), so the CLI's code and numbers do not change.
set_target_properties(${dtppo_py_libs} PROPERTIES POSITION_INDEPENDENT_CODE ON)
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  foreach(lib ${dtppo_py_libs})
    target_compile_options(${lib} PRIVATE -fno-semantic-interposition)
  endforeach()
endif()

pybind11_add_module(dtppo_python MODULE module.cpp config_glue.cpp env_binding.cpp policy_binding.cpp
                                        checkpoint_binding.cpp)
set_target_properties(dtppo_python PROPERTIES OUTPUT_NAME _core LIBRARY_OUTPUT_DIRECTORY ${dtppo_py_dir}/dtppo)
target_link_libraries(dtppo_python PRIVATE dtppo_cli_core dtppo_policy dtppo_convert dtppo_model
                                           nlohmann_json::nlohmann_json)
dtppo_warnings(dtppo_python)

# The pure-Python half of the package (the PettingZoo-shaped layer), next to the module in the build tree.
foreach(f __init__.py parallel_env.py spaces.py checkpoints.py)
  configure_file(dtppo/${f} ${dtppo_py_dir}/dtppo/${f} COPYONLY)
endforeach()

# Test helper: the C++ env on the same config and actions, for the determinism test.
add_executable(py_env_trace tests/env_trace.cpp config_glue.cpp)
target_include_directories(py_env_trace PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(py_env_trace PRIVATE dtppo_cli_core)
dtppo_warnings(py_env_trace)

# pytest under ctest (tools/run_tests.sh runs them): ctest -R python
foreach(t api determinism bad_input policy_checkpoint example)
  add_test(NAME python.${t} COMMAND ${Python_EXECUTABLE} -m pytest -q -p no:cacheprovider
                                    ${CMAKE_CURRENT_SOURCE_DIR}/tests/test_${t}.py)
  set_tests_properties(python.${t} PROPERTIES LABELS python TIMEOUT 600
    ENVIRONMENT "PYTHONPATH=${dtppo_py_dir};DTPPO_BIN_DIR=${CMAKE_BINARY_DIR}/bin;DTPPO_SOURCE_DIR=${CMAKE_SOURCE_DIR}")
endforeach()
