# safetensors read/write (host only): trainer checkpoints and converter input.
add_library(dtppo_safetensors safetensors.cpp)
target_include_directories(dtppo_safetensors PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(dtppo_safetensors PUBLIC nlohmann_json::nlohmann_json dtppo_formats)
dtppo_warnings(dtppo_safetensors)
