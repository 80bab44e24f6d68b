# trainer/eval: zero-shot evaluation on unseen maps and the paper's Table 1.
add_library(dtppo_eval evaluate.cpp planner_policy.cpp)
target_include_directories(dtppo_eval PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(dtppo_eval PUBLIC dtppo_sim)
dtppo_warnings(dtppo_eval)
