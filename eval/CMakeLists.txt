# eval/: zero-shot evaluation on unseen maps and the paper's Table 1. A stage above the sim, beside the
# trainer: it flies any policy (a blob, a checkpoint, a baseline) through a callback and needs only sim/.
add_library(dtppo_eval evaluate.cpp planner_policy.cpp)
target_include_directories(dtppo_eval PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(dtppo_eval PUBLIC dtppo_sim)
dtppo_warnings(dtppo_eval)
