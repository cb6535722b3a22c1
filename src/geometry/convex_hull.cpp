// Convex hull by Andrew's monotone chain (A. M. Andrew, "Another efficient algorithm for convex
// hulls in two dimensions", Information Processing Letters 9(5), 1979): sort by x, then build the
// lower and the upper chain, each popping points that do not turn left. O(n log n).
#include "geometry/convex_hull.h"

#include <algorithm>
#include <cstddef>

namespace lightbake {

namespace {

// Twice the signed area of the triangle (o, a, b): positive when o -> a -> b turns left.
double cross2(const glm::dvec2& o, const glm::dvec2& a, const glm::dvec2& b) {
  return (a.x - o.x) * (b.y - o.y) - (a.y - o.y) * (b.x - o.x);
}

}  // namespace

std::vector<glm::dvec2> convexHull(std::vector<glm::dvec2> p) {
  std::sort(p.begin(), p.end(), [](const glm::dvec2& a, const glm::dvec2& b) {
    return a.x < b.x || (a.x == b.x && a.y < b.y);
  });
  p.erase(std::unique(p.begin(), p.end()), p.end());
  if (p.size() < 3) return p;
  std::vector<glm::dvec2> hull(2 * p.size());
  std::size_t k = 0;
  // Lower chain, left to right.
  for (std::size_t i = 0; i < p.size(); ++i) {
    while (k >= 2 && cross2(hull[k - 2], hull[k - 1], p[i]) <= 0) --k;
    hull[k++] = p[i];
  }
  // Upper chain, right to left, never popping into the lower one.
  for (std::size_t i = p.size() - 1, t = k + 1; i > 0; --i) {
    while (k >= t && cross2(hull[k - 2], hull[k - 1], p[i - 1]) <= 0) --k;
    hull[k++] = p[i - 1];
  }
  // The last point pushed is the first again.
  hull.resize(k - 1);
  return hull;
}

}  // namespace lightbake
