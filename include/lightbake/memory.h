// Memory budgets. Before each large allocation lightbake estimates, from the counts the input
// declares (accessor counts, image sizes, triangles placed, texels and pages), what it is about
// to allocate, and refuses with an Error that names the element and the size when the run would
// pass its memory limit. So a hostile or oversized input fails at once with a message, instead
// of after minutes of swapping or with std::bad_alloc. docs/ALGORITHMS.md ("Memory budgets")
// gives each estimate and how it was measured.
#pragma once

#include <cstdint>
#include <string>

namespace lightbake {

// What a run may use when the caller does not say: 3/4 of this machine's physical memory, or of
// the control group's limit (cgroup v2 memory.max, as under Slurm or a container) when lower.
std::uint64_t defaultMemoryLimit();

// A limit of 0 means defaultMemoryLimit().
inline std::uint64_t effectiveMemoryLimit(std::uint64_t limit) {
  return limit != 0 ? limit : defaultMemoryLimit();
}

// "812 KiB", "1.5 GiB": bytes in binary units, three significant digits.
std::string formatBytes(std::uint64_t bytes);

}  // namespace lightbake
