// Least squares conformal maps (Levy, Petitjean, Ray and Maillot, "Least Squares Conformal Maps
// for Automatic Texture Atlas Generation", SIGGRAPH 2002).
//
// Per triangle, the complex equation sum_j W_j z_j = 0 (z = u + iv) with W_j the rotated edge
// opposite vertex j in the triangle's own plane, weighted by 1/sqrt(2 area); some vertices are
// held (two far apart, or those a caller gives) and the rest solved in the least-squares sense
// through the normal equations. Those are Hermitian, H_ik = sum over triangles of
// conj(W_i) W_k: one complex unknown per vertex, half the size of the real system (u and v
// apart) and a quarter of its entries, assembled straight from the triangles.
#include "unwrap/lscm.h"

#include <algorithm>
#include <cmath>
#include <complex>

#include <Eigen/Core>
#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>

namespace lightbake {
namespace {

using Complex = std::complex<double>;

// The triangle's coefficients W_j; false for a triangle without area.
bool lscmCoefficients(const glm::dvec3& p0, const glm::dvec3& p1, const glm::dvec3& p2,
                      Complex w[3]) {
  const glm::dvec3 e1 = p1 - p0, e2 = p2 - p0;
  const double len1 = glm::length(e1);
  const glm::dvec3 normal = glm::cross(e1, e2);
  const double twiceArea = glm::length(normal);
  if (!(len1 > 0) || !(twiceArea > 0)) return false;
  // The triangle in its own 2D frame.
  const glm::dvec3 xAxis = e1 / len1;
  const glm::dvec3 yAxis = glm::cross(normal / twiceArea, xAxis);
  const glm::dvec2 q[3] = {glm::dvec2(0.0), glm::dvec2(len1, 0.0),
                           glm::dvec2(glm::dot(e2, xAxis), glm::dot(e2, yAxis))};
  const double weight = 1.0 / std::sqrt(twiceArea);
  for (int j = 0; j < 3; ++j) {
    const glm::dvec2 d = (q[(j + 2) % 3] - q[(j + 1) % 3]) * weight;  // W_j
    w[j] = Complex(d.x, d.y);
  }
  return true;
}

// A reverse Cuthill-McKee order of the unknowns (breadth first from a vertex of least degree,
// neighbours by degree, reversed), over the graph of the triangles' free corners: a mesh's
// normal matrix then factors with fill like a band's, without the minimum-degree ordering that
// costs more than the factorization at these sizes. order[rank] = the unknown; rank[unknown].
std::vector<int> bandOrder(const std::vector<glm::uvec3>& triangles, const std::vector<int>& column,
                           int unknowns) {
  std::vector<int> start(static_cast<std::size_t>(unknowns) + 1, 0);
  for (const glm::uvec3& t : triangles)
    for (int i = 0; i < 3; ++i)
      if (column[t[i]] >= 0)
        for (int k = 0; k < 3; ++k)
          if (k != i && column[t[k]] >= 0) ++start[column[t[i]] + 1];
  for (int c = 0; c < unknowns; ++c) start[c + 1] += start[c];
  std::vector<int> fill(start.begin(), start.end() - 1), next(start.back());
  for (const glm::uvec3& t : triangles)
    for (int i = 0; i < 3; ++i)
      if (column[t[i]] >= 0)
        for (int k = 0; k < 3; ++k)
          if (k != i && column[t[k]] >= 0) next[fill[column[t[i]]]++] = column[t[k]];
  // Degree: distinct neighbours are not needed, the count of incidences orders as well.
  auto degree = [&](int c) { return start[c + 1] - start[c]; };
  std::vector<int> order;
  order.reserve(unknowns);
  std::vector<std::uint8_t> placed(unknowns, 0);
  std::vector<int> byDegree(unknowns);
  for (int c = 0; c < unknowns; ++c) byDegree[c] = c;
  std::stable_sort(byDegree.begin(), byDegree.end(),
                   [&](int x, int y) { return degree(x) < degree(y); });
  std::vector<int> around;
  for (int seed : byDegree) {
    if (placed[seed]) continue;
    placed[seed] = 1;
    for (std::size_t head = order.size(), end = (order.push_back(seed), order.size()); head < end;
         head = end, end = order.size())
      for (std::size_t q = head; q < end; ++q) {
        around.clear();
        for (int e = start[order[q]]; e < start[order[q] + 1]; ++e)
          if (!placed[next[e]]) {
            placed[next[e]] = 1;
            around.push_back(next[e]);
          }
        std::stable_sort(around.begin(), around.end(),
                         [&](int x, int y) { return degree(x) < degree(y); });
        order.insert(order.end(), around.begin(), around.end());
      }
  }
  std::vector<int> rank(unknowns);
  for (int r = 0; r < unknowns; ++r) rank[order[unknowns - 1 - r]] = r;
  return rank;
}

// One entry of the normal matrix's lower triangle (row >= column; entries at one place add up).
struct Entry {
  int row, column;
  Complex value;
};

// a * conj(b), without the NaN recovery of std::complex's product.
inline Complex timesConj(const Complex& a, const Complex& b) {
  return {a.real() * b.real() + a.imag() * b.imag(), a.imag() * b.real() - a.real() * b.imag()};
}

// Solves H z = rhs for the Hermitian positive definite H of `entries` by a Cholesky
// factorization H = L L^H within H's envelope (each row from its first entry to the diagonal):
// in a band order the envelope is the fill, with no symbolic analysis. False where H is not
// positive definite (a free vertex no held one reaches).
// first[r]: the column of row r's first entry (envelopeOf).
bool solveEnvelope(int n, const std::vector<Entry>& entries, const std::vector<int>& first,
                   std::vector<Complex>& z) {
  std::vector<std::size_t> offset(static_cast<std::size_t>(n) + 1, 0);
  for (int r = 0; r < n; ++r)
    offset[r + 1] = offset[r] + static_cast<std::size_t>(r - first[r] + 1);
  std::vector<Complex> l(offset[n], Complex(0.0));
  auto at = [&](int r, int c) -> Complex& { return l[offset[r] + (c - first[r])]; };
  for (const Entry& e : entries) at(e.row, e.column) += e.value;
  for (int i = 0; i < n; ++i) {
    const double diagonal = at(i, i).real();
    for (int j = first[i]; j < i; ++j) {
      Complex sum = at(i, j);
      for (int k = std::max(first[i], first[j]); k < j; ++k) sum -= timesConj(at(i, k), at(j, k));
      at(i, j) = sum / at(j, j).real();
    }
    double d = diagonal;
    for (int k = first[i]; k < i; ++k) d -= std::norm(at(i, k));
    if (!(d > 1e-12 * diagonal)) return false;
    at(i, i) = Complex(std::sqrt(d), 0.0);
  }
  // L y = rhs, then L^H z = y.
  for (int i = 0; i < n; ++i) {
    Complex sum = z[i];
    for (int k = first[i]; k < i; ++k) sum -= at(i, k) * z[k];
    z[i] = sum / at(i, i).real();
  }
  for (int i = n - 1; i >= 0; --i) {
    z[i] /= at(i, i).real();
    for (int k = first[i]; k < i; ++k) z[k] -= std::conj(at(i, k)) * z[i];
  }
  return true;
}

// Each row's first column in the lower triangle of `entries` (n rows), and the envelope's
// size: the entries from each row's first to its diagonal.
std::size_t envelopeOf(int n, const std::vector<Entry>& entries, std::vector<int>& first) {
  first.resize(static_cast<std::size_t>(n));
  for (int r = 0; r < n; ++r) first[r] = r;
  for (const Entry& e : entries) first[e.row] = std::min(first[e.row], e.column);
  std::size_t size = 0;
  for (int r = 0; r < n; ++r) size += static_cast<std::size_t>(r - first[r] + 1);
  return size;
}

// Solves for the vertices whose column is >= 0 (columns 0 .. unknowns-1), every other vertex v
// held at heldAt(v). Empty when the system cannot be solved.
template <typename HeldAt>
std::vector<Complex> solveHeld(const std::vector<glm::dvec3>& positions,
                               const std::vector<glm::uvec3>& triangles,
                               const std::vector<int>& column, int unknowns, HeldAt&& heldAt) {
  // Up to this many entries (64 MiB) the envelope of the band order is factored as it is: it
  // is faster than a minimum-degree ordering and its sparse factorization up to about 20,000
  // unknowns on a square grid, far more on a strip; beyond, the ordering's smaller fill wins.
  constexpr std::size_t kEnvelopeEntries = std::size_t(1) << 22;
  const std::vector<int> rank = bandOrder(triangles, column, unknowns);
  std::vector<Entry> entries;  // the lower triangle, by rank
  entries.reserve(triangles.size() * 6);
  std::vector<Complex> z(unknowns, Complex(0.0));  // the right-hand side, then the solution
  for (const glm::uvec3& t : triangles) {
    Complex w[3];
    if (!lscmCoefficients(positions[t.x], positions[t.y], positions[t.z], w)) continue;
    int r[3];
    for (int k = 0; k < 3; ++k) r[k] = column[t[k]] < 0 ? -1 : rank[column[t[k]]];
    Complex heldSum(0.0);
    for (int k = 0; k < 3; ++k)
      if (r[k] < 0) heldSum += w[k] * heldAt(t[k]);
    for (int i = 0; i < 3; ++i) {
      if (r[i] < 0) continue;
      z[r[i]] -= timesConj(heldSum, w[i]);
      for (int k = 0; k < 3; ++k)
        if (r[k] >= 0 && r[k] <= r[i]) entries.push_back({r[i], r[k], timesConj(w[k], w[i])});
    }
  }
  std::vector<int> first;
  if (envelopeOf(unknowns, entries, first) <= kEnvelopeEntries) {
    if (!solveEnvelope(unknowns, entries, first, z)) return {};
  } else {
    std::vector<Eigen::Triplet<Complex>> triplets;
    triplets.reserve(entries.size());
    for (const Entry& e : entries) triplets.emplace_back(e.row, e.column, e.value);
    Eigen::SparseMatrix<Complex> h(unknowns, unknowns);
    h.setFromTriplets(triplets.begin(), triplets.end());
    const Eigen::SimplicialLDLT<Eigen::SparseMatrix<Complex>, Eigen::Lower> solver(h);
    if (solver.info() != Eigen::Success) return {};
    // Not positive definite (a part no held vertex reaches): rounding leaves a tiny pivot
    // rather than a zero one, so the pivots are held to the envelope's bound.
    const Eigen::VectorXd diagonal = solver.permutationP() * h.diagonal().real();
    for (Eigen::Index i = 0; i < diagonal.size(); ++i)
      if (!(solver.vectorD()[i].real() > 1e-12 * diagonal[i])) return {};
    const Eigen::VectorXcd x = solver.solve(Eigen::Map<const Eigen::VectorXcd>(z.data(), unknowns));
    if (solver.info() != Eigen::Success) return {};
    for (int c = 0; c < unknowns; ++c) z[c] = x[c];
  }
  std::vector<Complex> out(unknowns);
  for (int c = 0; c < unknowns; ++c) {
    out[c] = z[rank[c]];
    if (!std::isfinite(out[c].real()) || !std::isfinite(out[c].imag())) return {};
  }
  return out;
}

}  // namespace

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

  // Unknowns: every vertex but the pins.
  std::vector<int> column(n, -1);
  int unknowns = 0;
  for (std::size_t i = 0; i < n; ++i)
    if (i != pin0 && i != pin1) column[i] = unknowns++;
  std::vector<glm::dvec2> uv(n);
  uv[pin0] = glm::dvec2(0.0);
  uv[pin1] = glm::dvec2(pinDistance, 0.0);
  if (unknowns > 0) {
    const std::vector<Complex> z =
        solveHeld(positions, triangles, column, unknowns,
                  [&](std::size_t v) { return v == pin0 ? Complex(0.0) : Complex(pinDistance); });
    if (z.empty()) return {};
    for (std::size_t i = 0; i < n; ++i)
      if (column[i] >= 0) uv[i] = glm::dvec2(z[column[i]].real(), z[column[i]].imag());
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

std::vector<glm::dvec2> lscmHeld(const std::vector<glm::dvec3>& positions,
                                 const std::vector<glm::uvec3>& triangles, std::size_t freeCount,
                                 const std::vector<glm::dvec2>& held) {
  if (freeCount == 0 || held.size() < 2 || held.size() + freeCount != positions.size()) return {};
  std::vector<int> column(positions.size(), -1);
  for (std::size_t i = 0; i < freeCount; ++i) column[i] = static_cast<int>(i);
  const std::vector<Complex> z =
      solveHeld(positions, triangles, column, static_cast<int>(freeCount), [&](std::size_t v) {
        const glm::dvec2 uv = held[v - freeCount];
        return Complex(uv.x, uv.y);
      });
  if (z.empty()) return {};
  std::vector<glm::dvec2> uv(freeCount);
  for (std::size_t i = 0; i < freeCount; ++i) uv[i] = glm::dvec2(z[i].real(), z[i].imag());
  return uv;
}

}  // namespace lightbake
