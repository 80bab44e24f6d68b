# The stage arrows of docs/ARCHITECTURE.md, checked over the include graph:
#   cmake -DROOT=<source dir> -P check_stage_arrows.cmake
# Every `#include "..."` of a stage's sources is resolved against the stage's own folder and the
# project's include roots; the stage of the file it names must be one the including stage may use.
# Fails (exit 1) naming every include that points the wrong way.
if(NOT ROOT)
  message(FATAL_ERROR "usage: cmake -DROOT=<source dir> -P check_stage_arrows.cmake")
endif()

# Stages, most specific folder first (a path belongs to the first that prefixes it).
set(_stage_dirs
  formats/include/dtppo/formats/host=formats_host
  formats/host=formats_host
  formats/safetensors=formats_host
  formats=formats
  runtime=runtime
  firmware_port=firmware_port
  sim=sim
  convert=convert
  trainer=trainer
  eval=eval
  tune=tune
  tools=tools
  python=python)

# What each stage may include (besides itself). tools/ and python/ are the top: they compose.
set(_allowed_formats "")
set(_allowed_formats_host formats)
set(_allowed_runtime formats)
set(_allowed_firmware_port runtime formats)
set(_allowed_sim formats)
set(_allowed_convert runtime formats formats_host)
set(_allowed_trainer sim runtime formats formats_host)
set(_allowed_eval sim formats)
set(_allowed_tune sim formats)
set(_allowed_tools convert trainer eval tune sim firmware_port runtime formats formats_host)
set(_allowed_python tools convert trainer eval tune sim firmware_port runtime formats formats_host)

# The include roots the build gives the stages (target_include_directories).
set(_roots . trainer formats formats/include runtime/include runtime/src firmware_port/include
           firmware_port/peer firmware_port/targets/host convert tools tools/cli python)

function(stage_of rel out)
  foreach(_pair ${_stage_dirs})
    string(REPLACE "=" ";" _p ${_pair})
    list(GET _p 0 _dir)
    list(GET _p 1 _stage)
    string(LENGTH "${_dir}/" _n)
    string(SUBSTRING "${rel}" 0 ${_n} _head)
    if(_head STREQUAL "${_dir}/")
      set(${out} ${_stage} PARENT_SCOPE)
      return()
    endif()
  endforeach()
  set(${out} "" PARENT_SCOPE)
endfunction()

set(_violations "")
set(_checked 0)
foreach(_pair ${_stage_dirs})
  string(REPLACE "=" ";" _p ${_pair})
  list(GET _p 0 _dir)
  file(GLOB_RECURSE _files RELATIVE ${ROOT} ${ROOT}/${_dir}/*.h ${ROOT}/${_dir}/*.hpp ${ROOT}/${_dir}/*.c
       ${ROOT}/${_dir}/*.cpp)
  foreach(_f ${_files})
    stage_of(${_f} _from)
    # a file is checked once, under the stage that owns it
    list(FIND _seen ${_f} _already)
    if(NOT _already EQUAL -1)
      continue()
    endif()
    list(APPEND _seen ${_f})
    get_filename_component(_fdir ${_f} DIRECTORY)
    file(STRINGS ${ROOT}/${_f} _lines REGEX "^[ \t]*#[ \t]*include[ \t]*\"")
    foreach(_line ${_lines})
      string(REGEX REPLACE "^[ \t]*#[ \t]*include[ \t]*\"([^\"]+)\".*" "\\1" _inc "${_line}")
      set(_target "")
      foreach(_r ${_fdir} ${_roots})
        if(EXISTS ${ROOT}/${_r}/${_inc} AND NOT IS_DIRECTORY ${ROOT}/${_r}/${_inc})
          file(REAL_PATH ${ROOT}/${_r}/${_inc} _abs)
          file(RELATIVE_PATH _target ${ROOT} ${_abs})
          break()
        endif()
      endforeach()
      if(_target STREQUAL "")
        continue()  # not a project header (generated, or a system header in quotes)
      endif()
      math(EXPR _checked "${_checked} + 1")
      stage_of(${_target} _to)
      if(_to STREQUAL "" OR _to STREQUAL _from)
        continue()
      endif()
      list(FIND _allowed_${_from} ${_to} _ok)
      if(_ok EQUAL -1)
        list(APPEND _violations "${_f}: #include \"${_inc}\" (${_from} -> ${_to})")
      endif()
    endforeach()
  endforeach()
endforeach()

if(_violations)
  list(LENGTH _violations _n)
  foreach(_v ${_violations})
    message("stage arrow not allowed: ${_v}")
  endforeach()
  message(FATAL_ERROR "${_n} include(s) point the wrong way (docs/ARCHITECTURE.md, Stages and arrows)")
endif()
message(STATUS "stage arrows: ${_checked} project includes, all along allowed arrows")
