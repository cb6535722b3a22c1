#include "core/paths.h"

namespace lightbake {
namespace fs = std::filesystem;

fs::path canonicalModelFolder(const fs::path& modelFile) {
  std::error_code ec;
  const fs::path absolute = fs::absolute(modelFile, ec);
  if (ec) return modelFile.parent_path().lexically_normal();
  const fs::path folder = fs::weakly_canonical(absolute.parent_path(), ec);
  return ec ? absolute.parent_path().lexically_normal() : folder;
}

bool liesInsideFolder(const fs::path& folder, const fs::path& resolved) {
  if (resolved.empty() || folder.empty()) return false;
  auto r = folder.begin();
  auto p = resolved.begin();
  for (; r != folder.end(); ++r, ++p) {
    // A trailing separator shows up as an empty last element; it names no further folder.
    if (r->empty() && std::next(r) == folder.end()) break;
    if (p == resolved.end() || *p != *r) return false;
  }
  return true;
}

fs::path resolveAgainstFolder(const fs::path& folder, const fs::path& relative) {
  std::error_code ec;
  const fs::path resolved = fs::weakly_canonical(folder / relative, ec);
  // Unresolvable (a loop of links, a component past the name limit): it cannot count as inside.
  return ec ? fs::path() : resolved;
}

}  // namespace lightbake
