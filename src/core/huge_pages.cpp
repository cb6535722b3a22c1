#include "core/huge_pages.h"

#include <cstdint>
#include <new>

#if defined(__linux__)
#include <sys/mman.h>
#endif

namespace lightbake {

#if defined(__linux__)
namespace {

// The size of a huge page on x86-64 and most ARM64 kernels.
constexpr std::size_t kHuge = std::size_t(1) << 21;

}  // namespace
#endif

void adviseHugePages(void* p, std::size_t bytes) {
#if defined(__linux__) && defined(MADV_HUGEPAGE)
  const auto begin = reinterpret_cast<std::uintptr_t>(p);
  const std::uintptr_t first = (begin + kHuge - 1) & ~(kHuge - 1);
  const std::uintptr_t last = (begin + bytes) & ~(kHuge - 1);
  // A refusal (no huge pages here, an old kernel) leaves ordinary pages: nothing to report.
  if (last > first) madvise(reinterpret_cast<void*>(first), last - first, MADV_HUGEPAGE);
#else
  (void)p;
  (void)bytes;
#endif
}

void* allocateBacked(std::size_t bytes) {
#if defined(__linux__)
  // 2 MiB-aligned and advised to be huge pages: then the first writes fault in 2 MiB at a time.
  // MAP_POPULATE alone was measured slower: on a virtual machine, writing 4 MiB so mapped
  // took 4-5 ms, as against 0.3-0.4 ms for huge pages (first touch included).
  // Whole huge pages: a part of one at the end would fault in 4 KiB pages.
  const std::size_t length = (bytes + kHuge - 1) & ~(kHuge - 1), mapped = length + kHuge;
  void* p = mmap(nullptr, mapped, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
  if (p == MAP_FAILED) throw std::bad_alloc();
  const auto base = reinterpret_cast<std::uintptr_t>(p);
  const std::uintptr_t first = (base + kHuge - 1) & ~(kHuge - 1);
  if (first > base) munmap(p, first - base);
  if (base + mapped > first + length)
    munmap(reinterpret_cast<void*>(first + length), base + mapped - (first + length));
  void* aligned = reinterpret_cast<void*>(first);
#if defined(MADV_HUGEPAGE)
  if (madvise(aligned, length, MADV_HUGEPAGE) == 0) return aligned;
#endif
    // No huge pages here: every page backed now, in one call, where the kernel can.
#if defined(MADV_POPULATE_WRITE)
  madvise(aligned, length, MADV_POPULATE_WRITE);
#endif
  return aligned;
#else
  return ::operator new(bytes);
#endif
}

void releaseBacked(void* p, std::size_t bytes) {
#if defined(__linux__)
  munmap(p, (bytes + kHuge - 1) & ~(kHuge - 1));
#else
  (void)bytes;
  ::operator delete(p);
#endif
}

}  // namespace lightbake
