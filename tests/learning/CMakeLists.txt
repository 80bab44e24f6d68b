# Learning is tested: a fixed-seed training run through the CLI must reach a stated collision-free
# success on unseen layouts of one map (about a minute on 2 cores).
dtppo_add_test(NAME test_learning SOURCES test_learning.cpp LIBS LABELS learning)
add_dependencies(test_learning dtppo)
