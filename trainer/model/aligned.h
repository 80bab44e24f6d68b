// Buffers of the model are 64-byte aligned. Not only for speed: Eigen peels unaligned heads of vectorised
// loops and reductions, so the bits of a result would depend on where the heap put a buffer. With aligned
// bases the same inputs give the same bits in every run (the determinism test relies on it).
#pragma once

#include <Eigen/Core>
#include <vector>

namespace dtppo::trainer {

template <class T>
using AVec = std::vector<T, Eigen::aligned_allocator<T>>;

// Workspace buffers only grow: a steady batch shape allocates nothing.
template <class V>
inline void grow(V& v, std::size_t n) {
  if (v.size() < n) v.resize(n);
}

}  // namespace dtppo::trainer
