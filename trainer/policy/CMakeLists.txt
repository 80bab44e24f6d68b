# trainer/policy: the trained model as the runtime flies it (blob export, a
# fleet of runtime contexts) for rollouts, evaluation, the demo and HIL checks.
add_library(dtppo_policy blob_export.cpp runtime_policy.cpp)
target_include_directories(dtppo_policy PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(dtppo_policy PUBLIC dtppo_model dtppo_runtime dtppo_formats_host)
dtppo_warnings(dtppo_policy)
