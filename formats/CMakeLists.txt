# formats/: the weights format (SPEC.md). The reader is freestanding; the writer is host-only.
# (formats/safetensors is added by the top-level CMakeLists, host only.)
add_library(dtppo_formats STATIC src/blob_reader.cpp src/crc32.cpp src/model_config.cpp)
target_include_directories(dtppo_formats PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
                                                $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
dtppo_freestanding(dtppo_formats)
# Installed and exported as dtppo::formats_reader (cmake/DtppoInstall.cmake).
set_target_properties(dtppo_formats PROPERTIES EXPORT_NAME formats_reader)
add_library(dtppo::formats_reader ALIAS dtppo_formats)

if(NOT DTPPO_TARGET_ONLY)
  # (the top level finds its packages after this directory)
  find_package(nlohmann_json 3 REQUIRED)
  add_library(dtppo_formats_host STATIC host/blob_writer.cpp)
  target_link_libraries(dtppo_formats_host PUBLIC dtppo_formats nlohmann_json::nlohmann_json)
  dtppo_warnings(dtppo_formats_host)
endif()

if(DTPPO_FUZZ)  # runtime/fuzz_blob_reader drives the reader: coverage feedback and sanitizers inside it
  target_compile_options(dtppo_formats PRIVATE -fsanitize=fuzzer-no-link,address,undefined)
endif()
