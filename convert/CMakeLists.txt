# convert/: the converter behind `dtppo convert` / `dtppo inspect` (checkpoint -> blob, calibration,
# quantisation, C arrays). A stage above the runtime: it runs the runtime for arena sizes and calibration.
add_library(dtppo_convert STATIC convert.cpp calibration.cpp quantize.cpp emit_c.cpp inspect.cpp)
target_include_directories(dtppo_convert PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(dtppo_convert PUBLIC dtppo_formats_host dtppo_safetensors dtppo_runtime)
dtppo_warnings(dtppo_convert)
