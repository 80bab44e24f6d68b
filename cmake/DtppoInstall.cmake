# `cmake --install`: the freestanding runtime and blob reader as a package other
# builds consume (docs/RUNTIME.md, section Install and consume).
#   component runtime: static libraries, headers, CMake package (dtppo::runtime,
#                      dtppo::formats_reader), pkg-config file dtppo.pc
#   component tools:   host executables (the dtppo CLI with the trainer, the
#                      firmware host process and peer, the benchmarks)
# Cross presets install their target's build the same way (component runtime).
include(CMakePackageConfigHelpers)

set(DTPPO_INSTALL_CMAKEDIR ${CMAKE_INSTALL_LIBDIR}/cmake/dtppo)

install(TARGETS dtppo_runtime dtppo_formats EXPORT dtppoTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT runtime
        INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(FILES ${PROJECT_SOURCE_DIR}/runtime/include/dtppo/dtppo_rt.h
        DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/dtppo COMPONENT runtime)
# The reader's headers, not the host writer's (formats/include/dtppo/formats/host).
install(FILES ${PROJECT_SOURCE_DIR}/formats/include/dtppo/formats/blob.h
              ${PROJECT_SOURCE_DIR}/formats/include/dtppo/formats/model_config.h
              ${PROJECT_SOURCE_DIR}/formats/include/dtppo/formats/range_shield.h
              ${PROJECT_SOURCE_DIR}/formats/include/dtppo/formats/policy_input.h
              ${PROJECT_SOURCE_DIR}/formats/include/dtppo/formats/tensor_names.h
              ${PROJECT_SOURCE_DIR}/formats/include/dtppo/formats/tensors.h
        DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/dtppo/formats COMPONENT runtime)
install(EXPORT dtppoTargets NAMESPACE dtppo:: DESTINATION ${DTPPO_INSTALL_CMAKEDIR} COMPONENT runtime)

# What the package reads and how it was built, stated in the config file and in dtppo.pc.
file(READ ${PROJECT_SOURCE_DIR}/formats/include/dtppo/formats/blob.h _blob_h)
if(NOT _blob_h MATCHES "#define DTPPO_BLOB_VERSION[ \t\\\n]+([0-9]+)u")
  message(FATAL_ERROR "DtppoInstall: no DTPPO_BLOB_VERSION in blob.h")
endif()
set(DTPPO_BLOB_VERSION_MAX ${CMAKE_MATCH_1})
set(DTPPO_BLOB_VERSION_MIN 1)
if(CMAKE_CROSSCOMPILING)
  set(DTPPO_PACKAGE_TARGET "${CMAKE_SYSTEM_PROCESSOR}")
  if(DTPPO_ARM_TARGET)
    set(DTPPO_PACKAGE_TARGET "${DTPPO_ARM_TARGET}")
  endif()
else()
  set(DTPPO_PACKAGE_TARGET "host-${CMAKE_SYSTEM_PROCESSOR}")
endif()
set(DTPPO_PACKAGE_CFLAGS "${DTPPO_ARM_CPU_FLAGS}")
if(DTPPO_ARM_CPU_FLAGS)
  set(DTPPO_PACKAGE_CFLAGS "${DTPPO_ARM_CPU_FLAGS} -mthumb")
endif()

configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/install/dtppoConfig.cmake.in
                              ${PROJECT_BINARY_DIR}/install/dtppoConfig.cmake
                              INSTALL_DESTINATION ${DTPPO_INSTALL_CMAKEDIR})
# 0.x: a minor release may break the API, so 0.1 satisfies requests for 0.1.* only.
write_basic_package_version_file(${PROJECT_BINARY_DIR}/install/dtppoConfigVersion.cmake
                                 VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
# Relocatable: the prefix is found from the .pc file's own place (cmake --install --prefix anywhere).
file(RELATIVE_PATH DTPPO_PC_TO_PREFIX /prefix/${CMAKE_INSTALL_LIBDIR}/pkgconfig /prefix)
string(REGEX REPLACE "/$" "" DTPPO_PC_TO_PREFIX "${DTPPO_PC_TO_PREFIX}")
configure_file(${PROJECT_SOURCE_DIR}/cmake/install/dtppo.pc.in ${PROJECT_BINARY_DIR}/install/dtppo.pc @ONLY)
install(FILES ${PROJECT_BINARY_DIR}/install/dtppoConfig.cmake ${PROJECT_BINARY_DIR}/install/dtppoConfigVersion.cmake
        DESTINATION ${DTPPO_INSTALL_CMAKEDIR} COMPONENT runtime)
install(FILES ${PROJECT_BINARY_DIR}/install/dtppo.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig
        COMPONENT runtime)

# Host tools, a separate component: `cmake --install build/release --component tools`.
foreach(_tool dtppo fw_host fw_peer bench_runtime bench_sim bench_trainer)
  if(TARGET ${_tool})
    install(TARGETS ${_tool} RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT tools)
  endif()
endforeach()
