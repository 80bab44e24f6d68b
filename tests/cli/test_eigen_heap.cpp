// The Eigen heap allocator an executable linked like `dtppo` uses (trainer/model/model.h,
// eigen_heap_alignment_ok): one copy serves every out-of-line call, and it must return blocks aligned as
// the model library assumes. Debian's static libceres.a (built for baseline x86-64) brought a plain-malloc
// copy with its covariance code, which `dtppo tune` links and the linker met before the model library's:
// aligned stores into its 16-byte blocks fault (SIGSEGV in the trainer's GELU backward) and Eigen's
// over-aligned free() of them corrupts the heap.
#include <gtest/gtest.h>

#include "model/model.h"
#include "tune/sysid.h"

TEST(EigenHeap, TheLinkedAllocatorServesTheModelLibrarysAlignment) {
  // Link the system identification as dtppo does (it pulls Ceres's covariance objects into the link).
  auto* volatile fit = &dtppo::tune::fit_drone_model;
  ASSERT_NE(fit, nullptr);
  EXPECT_TRUE(dtppo::trainer::eigen_heap_alignment_ok());
}
