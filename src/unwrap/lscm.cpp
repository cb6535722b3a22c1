// Least squares conformal maps (Levy, Petitjean, Ray and Maillot, "Least Squares Conformal Maps
// for Automatic Texture Atlas Generation", SIGGRAPH 2002).
//
// Per triangle, the complex equation sum_j W_j U_j = 0 with W_j the rotated edge opposite
// vertex j in the triangle's own plane, weighted by 1/sqrt(2 area); two vertices far apart are
// pinned and the rest solved in the least-squares sense through the normal equations.
#include "unwrap/lscm.h"

#include <cmath>

#include <Eigen/Dense>
#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>

namespace lightbake {

std::vector<glm::dvec2> lscm(const std::vector<glm::dvec3>& positions,
                             const std::vector<glm::uvec3>& triangles) {
  const std::size_t n = positions.size();
  if (n < 3 || triangles.empty()) return {};

  // Pins: the two vertices furthest apart along the mesh's longest bounding-box axis.
  glm::dvec3 lo = positions[0], hi = positions[0];
  for (const glm::dvec3& p : positions) {
    lo = glm::min(lo, p);
    hi = glm::max(hi, p);
  }
  const glm::dvec3 extent = hi - lo;
  const int axis =
      extent.x >= extent.y && extent.x >= extent.z ? 0 : (extent.y >= extent.z ? 1 : 2);
  std::size_t pin0 = 0, pin1 = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (positions[i][axis] < positions[pin0][axis]) pin0 = i;
    if (positions[i][axis] > positions[pin1][axis]) pin1 = i;
  }
  if (pin0 == pin1) return {};
  const double pinDistance = glm::length(positions[pin1] - positions[pin0]);

  // Unknowns: (u, v) of every vertex except the pins.
  std::vector<int> column(n, -1);
  int unknowns = 0;
  for (std::size_t i = 0; i < n; ++i)
    if (i != pin0 && i != pin1) column[i] = unknowns++;
  const glm::dvec2 pinned[2] = {glm::dvec2(0.0), glm::dvec2(pinDistance, 0.0)};
  auto pinValue = [&](std::size_t i) { return i == pin0 ? pinned[0] : pinned[1]; };

  std::vector<Eigen::Triplet<double>> entries;
  entries.reserve(triangles.size() * 12);
  Eigen::VectorXd rhs = Eigen::VectorXd::Zero(2 * static_cast<Eigen::Index>(triangles.size()));
  Eigen::Index row = 0;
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
    for (int j = 0; j < 3; ++j) {
      // W_j = (x_{j+2} - x_{j+1}) + i (y_{j+2} - y_{j+1})
      const glm::dvec2 w = (q[(j + 2) % 3] - q[(j + 1) % 3]) * weight;
      const std::size_t vertex = t[j];
      // Real row: wr*u - wi*v ; imaginary row: wi*u + wr*v
      if (column[vertex] >= 0) {
        const int c = column[vertex];
        entries.emplace_back(row, 2 * c, w.x);
        entries.emplace_back(row, 2 * c + 1, -w.y);
        entries.emplace_back(row + 1, 2 * c, w.y);
        entries.emplace_back(row + 1, 2 * c + 1, w.x);
      } else {
        const glm::dvec2 uv = pinValue(vertex);
        rhs[row] -= w.x * uv.x - w.y * uv.y;
        rhs[row + 1] -= w.y * uv.x + w.x * uv.y;
      }
    }
    row += 2;
  }
  std::vector<glm::dvec2> uv(n);
  uv[pin0] = pinned[0];
  uv[pin1] = pinned[1];
  // Small charts (most of a level's curved ones: a few facets) are solved dense: the sparse
  // solver's set-up (ordering, symbolic factorization, allocations) costs several times the
  // solve there. Both solve the same normal equations.
  constexpr int kDenseUnknowns = 48;
  if (unknowns > 0 && 2 * unknowns <= kDenseUnknowns) {
    Eigen::MatrixXd a = Eigen::MatrixXd::Zero(row, 2 * unknowns);
    for (const Eigen::Triplet<double>& e : entries) a(e.row(), e.col()) += e.value();
    const Eigen::MatrixXd normalMatrix = a.transpose() * a;
    const Eigen::LDLT<Eigen::MatrixXd> solver(normalMatrix);
    if (solver.info() != Eigen::Success) return {};
    const Eigen::VectorXd x = solver.solve(a.transpose() * rhs.head(row));
    if (solver.info() != Eigen::Success || !x.allFinite()) return {};
    for (std::size_t i = 0; i < n; ++i)
      if (column[i] >= 0) uv[i] = glm::dvec2(x[2 * column[i]], x[2 * column[i] + 1]);
  } else if (unknowns > 0) {
    Eigen::SparseMatrix<double> a(row, 2 * unknowns);
    a.setFromTriplets(entries.begin(), entries.end());
    const Eigen::SparseMatrix<double> normalMatrix = a.transpose() * a;
    Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver(normalMatrix);
    if (solver.info() != Eigen::Success) return {};
    const Eigen::VectorXd x = solver.solve(a.transpose() * rhs.head(row));
    if (solver.info() != Eigen::Success) return {};
    for (std::size_t i = 0; i < n; ++i)
      if (column[i] >= 0) uv[i] = glm::dvec2(x[2 * column[i]], x[2 * column[i] + 1]);
  }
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
