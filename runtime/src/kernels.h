// Float32 kernels of the runtime. Each kernel has a portable reference
// version (ref::, plain loops in the order of the equations) and, where it
// pays, an optimized one (opt::); tests/runtime checks opt == ref within a
// stated tolerance. The model code calls the k:: aliases at the bottom.
#pragma once

#include <stddef.h>
#include <stdint.h>

namespace dtppo::rt {

namespace ref {
// Y[r] = W X[r] + b for r < rows; W is [out, in] row-major; b may be null.
// X rows are ldx floats apart, Y rows ldy floats apart.
void linear(const float* W, const float* b, const float* X, size_t ldx, float* Y, size_t ldy, uint32_t rows,
            uint32_t out, uint32_t in);
}  // namespace ref

namespace opt {
void linear(const float* W, const float* b, const float* X, size_t ldx, float* Y, size_t ldy, uint32_t rows,
            uint32_t out, uint32_t in);
}  // namespace opt

// LayerNorm of MODEL.md (biased variance, eps 1e-5) of one vector of n.
void layernorm(const float* x, const float* g, const float* b, float* y, uint32_t n);
float gelu(float x);     // tanh form
float sigmoid(float x);  // 1 / (1 + exp(-x))
float tanh_f(float x);
float exp_f(float x);

}  // namespace dtppo::rt
