// Large buffers whose first touch costs less. The kernel hands out memory a 4 KiB page at a
// time, on first write, and in a virtual machine each such fault can cost about 10 us, so
// filling a fresh 100 MB buffer takes a quarter of a second, and a packer that builds a page's
// masks of megabytes would spend more on faults than on placing small charts. Two ways around
// it, for the two kinds of owner:
//
// - assignLarge, for a std::vector with the default allocator (the bake's and the texels'
//   arrays): asks for transparent huge pages before the first write, so that Linux, in its
//   common "madvise" mode, faults in 2 MiB at a time.
// - LargeBufferAllocator, for a vector whose type can name its allocator (the packer's run
//   masks): blocks of kLargeBufferBytes or more get a mapping of their own, 2 MiB-aligned and
//   advised to be huge pages (or, where the kernel refuses that, every page backed in one call).
//
// Both are best effort: where the system offers neither, memory is ordinary and only slower.
#pragma once

#include <cstddef>
#include <memory>
#include <vector>

namespace lightbake {

// Asks for huge pages over the 2 MiB-aligned part of [p, p + bytes); a no-op where the system
// has none. Only worth it before the memory is first written.
void adviseHugePages(void* p, std::size_t bytes);

// v, emptied, then n copies of value, written after the advice (reserve allocates without
// writing).
template <typename T>
void assignLarge(std::vector<T>& v, std::size_t n,
                 const typename std::vector<T>::value_type& value) {
  std::vector<T>().swap(v);
  v.reserve(n);
  adviseHugePages(v.data(), n * sizeof(T));
  v.assign(n, value);
}

// Blocks this large are worth a mapping of their own: 256 pages of 4 KiB, whose faults would
// cost more than the system call.
constexpr std::size_t kLargeBufferBytes = std::size_t(1) << 20;

// `bytes` of memory (meant for kLargeBufferBytes or more), on Linux a mapping of its own in huge
// pages where the kernel gives them, plain operator new elsewhere; throws std::bad_alloc when the
// system has none. Release with releaseBacked(p, bytes).
void* allocateBacked(std::size_t bytes);
void releaseBacked(void* p, std::size_t bytes);

// A std::allocator that takes blocks of kLargeBufferBytes or more from allocateBacked.
template <typename T>
struct LargeBufferAllocator {
  using value_type = T;
  LargeBufferAllocator() = default;
  template <typename U>
  LargeBufferAllocator(const LargeBufferAllocator<U>&) {}
  T* allocate(std::size_t n) {
    if (n * sizeof(T) >= kLargeBufferBytes) return static_cast<T*>(allocateBacked(n * sizeof(T)));
    return std::allocator<T>().allocate(n);
  }
  void deallocate(T* p, std::size_t n) {
    if (n * sizeof(T) >= kLargeBufferBytes) return releaseBacked(p, n * sizeof(T));
    std::allocator<T>().deallocate(p, n);
  }
  template <typename U>
  bool operator==(const LargeBufferAllocator<U>&) const {
    return true;
  }
  template <typename U>
  bool operator!=(const LargeBufferAllocator<U>&) const {
    return false;
  }
};

template <typename T>
using LargeVector = std::vector<T, LargeBufferAllocator<T>>;

}  // namespace lightbake
