// Least squares conformal maps (Levy, Petitjean, Ray and Maillot, "Least Squares Conformal Maps
// for Automatic Texture Atlas Generation", SIGGRAPH 2002).
//
// Per triangle, the complex equation sum_j W_j U_j = 0 with W_j the rotated edge opposite
// vertex j in the triangle's own plane, weighted by 1/sqrt(2 area); two vertices far apart are
// pinned and the rest solved in the least-squares sense through the normal equations, in
// complex numbers.
#include "unwrap/lscm.h"

#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdint>
#include <utility>

#include <Eigen/Dense>
#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>

namespace lightbake {

namespace {

// Below this many vertices a part of the dissection is not cut further.
constexpr std::size_t kDissectionLeaf = 16;

// A fill-reducing order for the normal matrix, by nested dissection on the geometry: the
// unknowns are split at the median of their longest 3D extent, the vertices of the upper half
// that border the lower half become the separator, which goes last, and both halves are
// ordered the same way first. The matrix's graph is the mesh's, so this gives the
// near-minimal fill that a general minimum-degree ordering finds, for a fraction of its cost.
// Returns the new column of each unknown; `vertexOf` gives an unknown's vertex.
class Dissection {
 public:
  Dissection(const std::vector<glm::dvec3>& positions, const std::vector<glm::uvec3>& triangles,
             const std::vector<int>& column, const std::vector<std::uint32_t>& vertexOf)
      : positions_(positions), vertexOf_(vertexOf), stamp_(vertexOf.size(), 0) {
    const std::size_t unknowns = vertexOf.size();
    first_.assign(unknowns + 1, 0);
    auto forEachLink = [&](auto visit) {
      for (const glm::uvec3& t : triangles)
        for (int j = 0; j < 3; ++j) {
          const int a = column[t[j]], b = column[t[(j + 1) % 3]];
          if (a >= 0 && b >= 0) visit(a, b);
        }
    };
    forEachLink([&](int a, int b) {
      ++first_[a + 1];
      ++first_[b + 1];
    });
    for (std::size_t i = 0; i < unknowns; ++i) first_[i + 1] += first_[i];
    neighbours_.resize(first_[unknowns]);
    std::vector<std::uint32_t> fill(first_.begin(), first_.end() - 1);
    forEachLink([&](int a, int b) {
      neighbours_[fill[a]++] = b;
      neighbours_[fill[b]++] = a;
    });
  }

  std::vector<int> newColumns() {
    std::vector<int> work(vertexOf_.size());
    for (std::size_t i = 0; i < work.size(); ++i) work[i] = static_cast<int>(i);
    order_.clear();
    order_.reserve(work.size());
    dissect(work.data(), work.data() + work.size());
    std::vector<int> newColumn(work.size());
    for (std::size_t k = 0; k < order_.size(); ++k) newColumn[order_[k]] = static_cast<int>(k);
    return newColumn;
  }

 private:
  void dissect(int* begin, int* end) {
    const auto size = static_cast<std::size_t>(end - begin);
    if (size <= kDissectionLeaf) {
      order_.insert(order_.end(), begin, end);
      return;
    }
    glm::dvec3 lo = at(*begin), hi = lo;
    for (const int* u = begin; u != end; ++u) {
      lo = glm::min(lo, at(*u));
      hi = glm::max(hi, at(*u));
    }
    const glm::dvec3 extent = hi - lo;
    const int axis =
        extent.x >= extent.y && extent.x >= extent.z ? 0 : (extent.y >= extent.z ? 1 : 2);
    int* middle = begin + size / 2;
    std::nth_element(begin, middle, end, [&](int a, int b) {
      const double pa = at(a)[axis], pb = at(b)[axis];
      return pa < pb || (pa == pb && a < b);
    });
    const std::uint32_t lower = ++stamps_;
    for (const int* u = begin; u != middle; ++u) stamp_[*u] = lower;
    // The upper half's vertices with a neighbour in the lower half: the separator, moved last.
    int* separator = std::stable_partition(middle, end, [&](int u) {
      for (std::uint32_t k = first_[u]; k < first_[u + 1]; ++k)
        if (stamp_[neighbours_[k]] == lower) return false;
      return true;
    });
    dissect(begin, middle);
    dissect(middle, separator);
    order_.insert(order_.end(), separator, end);
  }

  glm::dvec3 at(int unknown) const { return positions_[vertexOf_[unknown]]; }

  const std::vector<glm::dvec3>& positions_;
  const std::vector<std::uint32_t>& vertexOf_;
  std::vector<std::uint32_t> first_, neighbours_;  // each unknown's neighbours (with repeats)
  std::vector<std::uint32_t> stamp_;
  std::uint32_t stamps_ = 0;
  std::vector<int> order_;
};

// Pins: the two vertices furthest apart along the mesh's longest bounding-box axis.
std::pair<std::size_t, std::size_t> pinsOf(const std::vector<glm::dvec3>& positions) {
  glm::dvec3 lo = positions[0], hi = positions[0];
  for (const glm::dvec3& p : positions) {
    lo = glm::min(lo, p);
    hi = glm::max(hi, p);
  }
  const glm::dvec3 extent = hi - lo;
  const int axis =
      extent.x >= extent.y && extent.x >= extent.z ? 0 : (extent.y >= extent.z ? 1 : 2);
  std::size_t pin0 = 0, pin1 = 0;
  for (std::size_t i = 0; i < positions.size(); ++i) {
    if (positions[i][axis] < positions[pin0][axis]) pin0 = i;
    if (positions[i][axis] > positions[pin1][axis]) pin1 = i;
  }
  return {pin0, pin1};
}

}  // namespace

std::vector<glm::dvec2> lscm(const std::vector<glm::dvec3>& positions,
                             const std::vector<glm::uvec3>& triangles) {
  const std::size_t n = positions.size();
  if (n < 3 || triangles.empty()) return {};

  const std::pair<std::size_t, std::size_t> pins = pinsOf(positions);
  const std::size_t pin0 = pins.first, pin1 = pins.second;
  if (pin0 == pin1) return {};
  const double pinDistance = glm::length(positions[pin1] - positions[pin0]);

  // Unknowns: U = u + i v of every vertex except the pins. The energy is |C U + C_p U_p|^2
  // with one complex row per triangle; its normal equations (C^H C) U = -C^H C_p U_p are
  // assembled per triangle straight into the Hermitian matrix, half the size of the real
  // system of (u, v) pairs with the same solution, and factored once.
  using Complex = std::complex<double>;
  std::vector<int> column(n, -1);
  int unknowns = 0;
  for (std::size_t i = 0; i < n; ++i)
    if (i != pin0 && i != pin1) column[i] = unknowns++;
  // Small charts (most of a level's curved ones: a few facets) are solved dense: the sparse
  // solver's set-up (ordering, symbolic factorization, allocations) costs several times the
  // solve there. Larger ones are numbered in a fill-reducing order first.
  constexpr int kDenseUnknowns = 32;
  if (unknowns > kDenseUnknowns) {
    std::vector<std::uint32_t> vertexOf(static_cast<std::size_t>(unknowns));
    for (std::size_t i = 0; i < n; ++i)
      if (column[i] >= 0) vertexOf[column[i]] = static_cast<std::uint32_t>(i);
    const std::vector<int> newColumn =
        Dissection(positions, triangles, column, vertexOf).newColumns();
    for (int& c : column)
      if (c >= 0) c = newColumn[c];
  }
  const Complex pinned[2] = {Complex(0.0), Complex(pinDistance, 0.0)};
  auto pinValue = [&](std::size_t i) { return i == pin0 ? pinned[0] : pinned[1]; };

  std::vector<Eigen::Triplet<Complex>> entries;  // lower triangle of C^H C
  entries.reserve(triangles.size() * 6);
  Eigen::VectorXcd rhs = Eigen::VectorXcd::Zero(unknowns);
  for (const glm::uvec3& t : triangles) {
    const glm::dvec3 p0 = positions[t.x], p1 = positions[t.y], p2 = positions[t.z];
    // The triangle in its own 2D frame.
    const glm::dvec3 e1 = p1 - p0, e2 = p2 - p0;
    const double len1 = glm::length(e1);
    const glm::dvec3 normal = glm::cross(e1, e2);
    const double twiceArea = glm::length(normal);
    if (!(len1 > 0) || !(twiceArea > 0)) continue;
    const glm::dvec3 xAxis = e1 / len1;
    const glm::dvec3 yAxis = glm::cross(normal / twiceArea, xAxis);
    const glm::dvec2 q[3] = {glm::dvec2(0.0), glm::dvec2(len1, 0.0),
                             glm::dvec2(glm::dot(e2, xAxis), glm::dot(e2, yAxis))};
    const double weight = 1.0 / std::sqrt(twiceArea);
    // W_j = (x_{j+2} - x_{j+1}) + i (y_{j+2} - y_{j+1}), the row's coefficient of vertex j.
    Complex w[3];
    for (int j = 0; j < 3; ++j) {
      const glm::dvec2 d = (q[(j + 2) % 3] - q[(j + 1) % 3]) * weight;
      w[j] = Complex(d.x, d.y);
    }
    Complex pinnedPart(0.0);  // the row's known part, C_p U_p
    for (int j = 0; j < 3; ++j)
      if (column[t[j]] < 0) pinnedPart += w[j] * pinValue(t[j]);
    for (int j = 0; j < 3; ++j) {
      const int r = column[t[j]];
      if (r < 0) continue;
      rhs[r] -= std::conj(w[j]) * pinnedPart;
      for (int k = 0; k < 3; ++k) {
        const int c = column[t[k]];
        if (c >= 0 && c <= r) entries.emplace_back(r, c, std::conj(w[j]) * w[k]);
      }
    }
  }
  std::vector<glm::dvec2> uv(n);
  uv[pin0] = glm::dvec2(pinned[0].real(), pinned[0].imag());
  uv[pin1] = glm::dvec2(pinned[1].real(), pinned[1].imag());
  Eigen::VectorXcd x;
  // With two vertices pinned the matrix is positive definite: Cholesky needs no pivoting.
  if (unknowns > 0 && unknowns <= kDenseUnknowns) {
    Eigen::MatrixXcd normalMatrix = Eigen::MatrixXcd::Zero(unknowns, unknowns);
    for (const Eigen::Triplet<Complex>& e : entries) normalMatrix(e.row(), e.col()) += e.value();
    const Eigen::LLT<Eigen::MatrixXcd, Eigen::Lower> solver(normalMatrix);
    if (solver.info() != Eigen::Success) return {};
    x = solver.solve(rhs);
  } else if (unknowns > 0) {
    Eigen::SparseMatrix<Complex> normalMatrix(unknowns, unknowns);
    normalMatrix.setFromTriplets(entries.begin(), entries.end());
    // The columns are in dissection order already.
    const Eigen::SimplicialLDLT<Eigen::SparseMatrix<Complex>, Eigen::Lower,
                                Eigen::NaturalOrdering<int>>
        solver(normalMatrix);
    if (solver.info() != Eigen::Success) return {};
    x = solver.solve(rhs);
    if (solver.info() != Eigen::Success) return {};
  }
  if (!x.allFinite()) return {};
  for (std::size_t i = 0; i < n; ++i)
    if (column[i] >= 0) uv[i] = glm::dvec2(x[column[i]].real(), x[column[i]].imag());
  // Orientation and scale: same winding as in 3D, UV area = 3D area.
  double areaUV = 0.0, area3D = 0.0;
  for (const glm::uvec3& t : triangles) {
    const glm::dvec2 a = uv[t.y] - uv[t.x], b = uv[t.z] - uv[t.x];
    areaUV += 0.5 * (a.x * b.y - a.y * b.x);
    area3D += 0.5 * glm::length(glm::cross(positions[t.y] - positions[t.x],
                                           positions[t.z] - positions[t.x]));
  }
  if (!std::isfinite(areaUV) || areaUV == 0.0) return {};
  const double flip = areaUV < 0 ? -1.0 : 1.0;
  const double scale = std::sqrt(area3D / std::abs(areaUV));
  for (glm::dvec2& p : uv) p = glm::dvec2(flip * p.x, p.y) * scale;
  return uv;
}

}  // namespace lightbake
