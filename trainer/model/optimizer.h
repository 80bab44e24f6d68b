// Adam over the flat parameter buffer (PyTorch's torch.optim.Adam update, bias-corrected) and global
// gradient-norm clipping (torch.nn.utils.clip_grad_norm_). The moments share the parameter table's layout.
// Deterministic: the norm is a sequential double-precision sum, the update is elementwise.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "aligned.h"

namespace dtppo::trainer {

struct AdamConfig {
  double lr = 5e-4;  // the paper's table
  double beta1 = 0.9;
  double beta2 = 0.999;
  double eps = 1e-5;  // CleanRL's PPO
};

template <class T>
struct AdamState {
  AVec<T> m, v;     // first and second moments, same length as the flat parameter buffer
  std::int64_t step = 0;   // number of updates taken
  void reset(std::size_t n) {
    m.assign(n, T(0));
    v.assign(n, T(0));
    step = 0;
  }
};

// sqrt(sum g^2), summed in double.
template <class T>
double global_grad_norm(const T* g, std::size_t n);

// Scales g so its global norm is at most max_norm (no-op when max_norm <= 0). Returns the norm before clipping.
template <class T>
double clip_grad_norm(T* g, std::size_t n, double max_norm);

// One Adam update with learning rate lr (pass cfg.lr, or an annealed value).
template <class T>
void adam_step(T* params, const T* grads, AdamState<T>& s, const AdamConfig& cfg, double lr);

}  // namespace dtppo::trainer
