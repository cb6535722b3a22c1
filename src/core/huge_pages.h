// Large buffers whose first touch costs less: memory is handed out by the kernel a page at a
// time, on first write, and in a virtual machine each such fault can cost about 10 us per
// 4 KiB page (measured on the 2-core test machine), so filling a fresh 100 MB buffer takes a
// quarter of a second. Linux's transparent huge pages, in their common "madvise" mode, fault
// in 2 MiB at a time where the program asks for it; this asks for it.
#pragma once

#include <cstddef>
#include <vector>

namespace lightbake {

// Asks for huge pages over the 2 MiB-aligned part of [p, p + bytes); best effort, a no-op where
// the system has none. Only worth it before the memory is first written.
void adviseHugePages(void* p, std::size_t bytes);

// v, empty, then n copies of value, written after the advice (reserve allocates without
// writing).
template <typename T>
void assignLarge(std::vector<T>& v, std::size_t n,
                 const typename std::vector<T>::value_type& value) {
  std::vector<T>().swap(v);
  v.reserve(n);
  adviseHugePages(v.data(), n * sizeof(T));
  v.assign(n, value);
}

}  // namespace lightbake
