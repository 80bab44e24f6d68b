# The double-precision reference implementation of docs/MODEL.md (tests only;
# the trainer's parity tests may link it too).
add_library(dtppo_reference_model STATIC reference_model.cpp)
target_include_directories(dtppo_reference_model PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(dtppo_reference_model PUBLIC dtppo_formats)
dtppo_warnings(dtppo_reference_model)
