dtppo_add_test(NAME test_runtime_parity SOURCES test_parity.cpp
               LIBS dtppo_runtime dtppo_formats_host dtppo_reference_model)
dtppo_add_test(NAME test_runtime_api SOURCES test_api.cpp
               LIBS dtppo_runtime dtppo_formats_host dtppo_reference_model)
dtppo_add_test(NAME test_runtime_zero_alloc SOURCES test_zero_alloc.cpp
               LIBS dtppo_runtime dtppo_formats_host dtppo_reference_model)
dtppo_add_test(NAME test_runtime_kernels SOURCES test_kernels.cpp LIBS dtppo_runtime)
dtppo_add_benchmark(NAME bench_runtime SOURCES bench_runtime.cpp
                    LIBS dtppo_runtime dtppo_formats_host dtppo_reference_model Eigen3::Eigen)
# GCC 12 flags Eigen's AVX-512 intrinsics wrappers (system headers inlined into this TU).
target_compile_options(bench_runtime PRIVATE -Wno-maybe-uninitialized)
