# tune/: Ceres / NLopt tuning of the world (`dtppo tune`): system identification, map generator
# parameters, reward weights. A stage above the sim: it needs only sim/.
add_library(dtppo_tune sysid.cpp map_tune.cpp reward_search.cpp)
target_include_directories(dtppo_tune PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(dtppo_tune PUBLIC dtppo_sim PRIVATE Ceres::ceres NLopt::nlopt nlohmann_json::nlohmann_json)
dtppo_warnings(dtppo_tune)
