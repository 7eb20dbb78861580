// An allocator for large arrays: blocks of 2 MB and more are 2 MB aligned and marked for
// transparent huge pages (madvise), so filling them costs one page fault per 2 MB instead of per
// 4 kB, and random reads miss the TLB far less. Used by the long per-sample arrays of a sequence (an
// hour of IMU at 200 Hz is ~230 MB; IMU + ground-truth sampling 1.47 s with 4 kB pages, 0.63 s with
// huge pages) and by the renderer's texture pyramids and triangle records (read at random).
// Header-only and a leaf: any module may include it (common/ includes nothing of palsim).
#pragma once

#include <sys/mman.h>

#include <cstddef>
#include <cstdlib>
#include <new>
#include <vector>

namespace palsim {

template <class T>
struct HugePageAllocator {
  using value_type = T;
  static constexpr std::size_t kHugePage = std::size_t(2) << 20;
  static constexpr std::size_t kAlign = alignof(T) > 16 ? alignof(T) : 16;

  HugePageAllocator() = default;
  template <class U>
  HugePageAllocator(const HugePageAllocator<U>&) {}

  T* allocate(std::size_t n) {
    const std::size_t bytes = n * sizeof(T);
    if (bytes < kHugePage) return static_cast<T*>(::operator new(bytes, std::align_val_t(kAlign)));
    const std::size_t size = (bytes + kHugePage - 1) / kHugePage * kHugePage;
    void* p = std::aligned_alloc(kHugePage, size);
    if (!p) throw std::bad_alloc();
    ::madvise(p, size, MADV_HUGEPAGE);  // a hint: without THP support it is ordinary memory
    return static_cast<T*>(p);
  }
  void deallocate(T* p, std::size_t n) {
    if (n * sizeof(T) < kHugePage) {
      ::operator delete(p, std::align_val_t(kAlign));
    } else {
      std::free(p);
    }
  }
  template <class U>
  bool operator==(const HugePageAllocator<U>&) const {
    return true;
  }
};

/// A std::vector on huge pages.
template <class T>
using HugePageVector = std::vector<T, HugePageAllocator<T>>;

}  // namespace palsim
