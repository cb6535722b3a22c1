// A running account of the large allocations a stage is about to make (memory.h), checked
// against the run's limit before each one. Sizes are computed in saturating arithmetic, so a
// declared count of 2^62 elements is a size past any limit, never a wrapped small one.
#pragma once

#include <cstdint>
#include <limits>
#include <string>

namespace lightbake {

// a * b, or the largest uint64 when that overflows.
inline std::uint64_t saturatingMultiply(std::uint64_t a, std::uint64_t b) {
  if (a != 0 && b > std::numeric_limits<std::uint64_t>::max() / a)
    return std::numeric_limits<std::uint64_t>::max();
  return a * b;
}
inline std::uint64_t saturatingAdd(std::uint64_t a, std::uint64_t b) {
  return b > std::numeric_limits<std::uint64_t>::max() - a
             ? std::numeric_limits<std::uint64_t>::max()
             : a + b;
}

// What this process holds in memory now (its resident set), 0 where the system does not say.
std::uint64_t residentBytes();

class MemoryBudget {
 public:
  // `limit` 0: defaultMemoryLimit(). `limitName` is how messages name the limit's option
  // ("LoadOptions::memoryLimit"), so that a front end can put its flag in its place.
  MemoryBudget(std::uint64_t limit, std::string limitName);

  // Records `bytes` more, about to be allocated and kept, for `what` ("file: meshes[2] placed by
  // nodes[7]"). Throws Error("{what} would take about {bytes} ({total} with what is already
  // held), past the memory limit of {limit} ({limitName}){advice}") when the total would pass
  // the limit.
  void charge(std::uint64_t bytes, const std::string& what, const std::string& advice = "");
  // Checks that `bytes` more, allocated for a while and freed again, fit beside what is charged.
  void checkTransient(std::uint64_t bytes, const std::string& what,
                      const std::string& advice = "") const;

  std::uint64_t charged() const { return charged_; }
  std::uint64_t limit() const { return limit_; }

 private:
  [[noreturn]] void refuse(std::uint64_t bytes, std::uint64_t total, const std::string& what,
                           const std::string& advice) const;

  std::uint64_t limit_;
  std::string limitName_;
  std::uint64_t charged_ = 0;
};

}  // namespace lightbake
