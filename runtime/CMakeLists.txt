# runtime/: freestanding inference. Links nothing (the dependency rule of DESIGN.md).
add_library(dtppo_runtime STATIC version.cpp)
target_include_directories(dtppo_runtime PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
dtppo_freestanding(dtppo_runtime)
