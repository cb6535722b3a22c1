#include "core/memory_budget.h"

#include <cmath>
#include <fstream>
#include <utility>

#include <fmt/format.h>
#include <unistd.h>

#include <lightbake/error.h>
#include <lightbake/memory.h>

namespace lightbake {

namespace {

std::uint64_t physicalMemory() {
  const long pages = ::sysconf(_SC_PHYS_PAGES), pageSize = ::sysconf(_SC_PAGE_SIZE);
  if (pages <= 0 || pageSize <= 0) return std::uint64_t(8) << 30;  // unknown: assume 8 GiB
  return static_cast<std::uint64_t>(pages) * static_cast<std::uint64_t>(pageSize);
}

// cgroup v2's memory.max for this process's group ("max" or absent: none).
std::uint64_t controlGroupLimit() {
  std::ifstream groups("/proc/self/cgroup");
  std::string line, path;
  while (std::getline(groups, line))
    if (line.rfind("0::", 0) == 0) path = line.substr(3);
  if (path.empty()) return 0;
  std::ifstream limit("/sys/fs/cgroup" + path + "/memory.max");
  std::string text;
  if (!(limit >> text) || text == "max") return 0;
  try {
    return std::stoull(text);
  } catch (const std::exception&) {
    return 0;
  }
}

}  // namespace

std::uint64_t residentBytes() {
  std::ifstream statm("/proc/self/statm");
  std::uint64_t size = 0, resident = 0;
  if (!(statm >> size >> resident)) return 0;
  return resident * static_cast<std::uint64_t>(::sysconf(_SC_PAGE_SIZE));
}

std::uint64_t defaultMemoryLimit() {
  static const std::uint64_t limit = [] {
    std::uint64_t available = physicalMemory();
    if (const std::uint64_t group = controlGroupLimit(); group != 0 && group < available)
      available = group;
    return available / 4 * 3;
  }();
  return limit;
}

std::string formatBytes(std::uint64_t bytes) {
  static const char* kUnits[] = {"bytes", "KiB", "MiB", "GiB", "TiB", "PiB", "EiB"};
  if (bytes == std::numeric_limits<std::uint64_t>::max()) return "more than 16 EiB";
  if (bytes < 1024) return fmt::format("{} bytes", bytes);
  double value = static_cast<double>(bytes);
  int unit = 0;
  while (value >= 1024.0 && unit < 6) {
    value /= 1024.0;
    ++unit;
  }
  const int decimals = value < 10 ? 2 : value < 100 ? 1 : 0;
  return fmt::format("{:.{}f} {}", value, decimals, kUnits[unit]);
}

MemoryBudget::MemoryBudget(std::uint64_t limit, std::string limitName)
    : limit_(effectiveMemoryLimit(limit)), limitName_(std::move(limitName)) {}

void MemoryBudget::charge(std::uint64_t bytes, const std::string& what, const std::string& advice) {
  const std::uint64_t total = saturatingAdd(charged_, bytes);
  if (total > limit_) refuse(bytes, total, what, advice);
  charged_ = total;
}

void MemoryBudget::checkTransient(std::uint64_t bytes, const std::string& what,
                                  const std::string& advice) const {
  const std::uint64_t total = saturatingAdd(charged_, bytes);
  if (total > limit_) refuse(bytes, total, what, advice);
}

void MemoryBudget::refuse(std::uint64_t bytes, std::uint64_t total, const std::string& what,
                          const std::string& advice) const {
  // The total only where what is held already makes a difference worth saying.
  const std::string sum = total - bytes > bytes / 100
                              ? fmt::format(" ({} with what is already held)", formatBytes(total))
                              : "";
  throw Error(fmt::format("{} would take about {}{}, past the memory limit of {} ({}){}", what,
                          formatBytes(bytes), sum, formatBytes(limit_), limitName_, advice));
}

}  // namespace lightbake
