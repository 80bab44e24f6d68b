// Buffers of the model are 64-byte aligned. Not only for speed: Eigen peels unaligned heads of vectorised
// loops and reductions, so the bits of a result would depend on where the heap put a buffer. With aligned
// bases the same inputs give the same bits in every run (the determinism test relies on it).
// The allocator is ours, not Eigen's aligned_allocator: Eigen's alignment follows the instruction set of
// the translation unit (32 bytes for AVX2, 64 for AVX-512), and the model library may be built for AVX-512
// while the code around it is not (trainer/CMakeLists.txt); the linker then keeps one instantiation of the
// allocator for all of them. A fixed 64 holds for every instruction set.
#pragma once

#include <cstddef>
#include <new>
#include <vector>

namespace dtppo::trainer {

template <class T>
struct Aligned64Allocator {
  using value_type = T;
  static constexpr std::align_val_t kAlign{64};
  Aligned64Allocator() = default;
  template <class U>
  Aligned64Allocator(const Aligned64Allocator<U>&) noexcept {}
  T* allocate(std::size_t n) { return static_cast<T*>(::operator new(n * sizeof(T), kAlign)); }
  void deallocate(T* p, std::size_t) noexcept { ::operator delete(p, kAlign); }
};
template <class T, class U>
bool operator==(const Aligned64Allocator<T>&, const Aligned64Allocator<U>&) noexcept {
  return true;
}
template <class T, class U>
bool operator!=(const Aligned64Allocator<T>&, const Aligned64Allocator<U>&) noexcept {
  return false;
}

template <class T>
using AVec = std::vector<T, Aligned64Allocator<T>>;

// Workspace buffers only grow: a steady batch shape allocates nothing.
template <class V>
inline void grow(V& v, std::size_t n) {
  if (v.size() < n) v.resize(n);
}

}  // namespace dtppo::trainer
