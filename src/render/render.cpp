// The rasterizer: cameras, near-plane clipping, tiled z-buffered coverage, shading, resolve.
//
// Triangles are set up in parallel (chunks gathered in order), binned to tiles in triangle
// order, and each tile is rasterized by one task walking its bin in that order, so the
// z-buffer's ties (the first triangle wins) and hence the image do not depend on the thread
// count. Samples keep a visibility buffer (triangle + barycentrics); the tile's task then shades
// each visible sample once, and the resolve averages each pixel's samples.
#include <algorithm>
#include <cmath>
#include <limits>

#include <fmt/format.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>
#include <glm/gtc/matrix_transform.hpp>

#include <lightbake/error.h>
#include <lightbake/render.h>

#include "core/math.h"
#include "render/render_internal.h"

namespace lightbake {
namespace {

using renderer::SampleHit;
using renderer::Shader;

constexpr int kTileSize = 32;  // samples; small enough to balance, large enough to bin cheaply
constexpr float kAutoFovRadians = 0.8f;
// About 1 GiB of per-sample buffers (depth, visibility, value: 29 bytes a sample).
constexpr long long kMaxSamples = 36'000'000;
// Triangles set up per task; results are gathered in chunk order, so independent of threads.
constexpr std::uint32_t kSetUpChunk = 4096;

// A camera's mapping from view space (looking down -Z) onto a grid of width x height samples
// (x right, y down, sample centres at half-integers).
struct Projection {
  bool perspective = true;
  double scaleX = 1.0, scaleY = 1.0;  // NDC per view unit (divided by depth in perspective)
  double width = 1.0, height = 1.0;
  float znear = 0.0f;

  glm::dvec2 toGrid(const glm::vec3& v) const {
    const double w = perspective ? -static_cast<double>(v.z) : 1.0;
    const double ndcX = scaleX * v.x / w, ndcY = scaleY * v.y / w;
    return {(ndcX * 0.5 + 0.5) * width, (0.5 - ndcY * 0.5) * height};
  }
  // Linear in screen space, larger nearer: 1/depth in perspective, z itself orthographically.
  double depthKey(const glm::vec3& v) const {
    return perspective ? 1.0 / -static_cast<double>(v.z) : static_cast<double>(v.z);
  }
  // The weight that makes interpolation perspective-correct.
  double weight(const glm::vec3& v) const {
    return perspective ? 1.0 / -static_cast<double>(v.z) : 1.0;
  }
};

Projection makeProjection(const Camera& camera, double width, double height) {
  Projection p;
  p.perspective = camera.perspective;
  p.width = width;
  p.height = height;
  const double aspect = width / height;
  if (camera.perspective) {
    const double f = 1.0 / std::tan(0.5 * static_cast<double>(camera.yfovRadians));
    p.scaleY = f;
    p.scaleX = f / aspect;
  } else {
    p.scaleY = 1.0 / camera.ymag;
    p.scaleX = 1.0 / (camera.ymag * aspect);
  }
  // glTF asks for znear > 0 in perspective; orthographic may use 0.
  p.znear = std::max(camera.znear, camera.perspective ? 1e-6f : 0.0f);
  return p;
}

// The camera node's scale is dropped (glTF cameras do not scale), so that a scaled node still
// gives an undistorted view with the file's field of view.
glm::mat4 viewFromWorldOf(const Camera& camera) {
  glm::mat4 worldFromCamera = camera.worldFromCamera;
  for (int axis = 0; axis < 3; ++axis) {
    const glm::vec3 column(worldFromCamera[axis]);
    const float length = glm::length(column);
    if (length > 0.0f) worldFromCamera[axis] = glm::vec4(column / length, 0.0f);
  }
  return glm::inverse(worldFromCamera);
}

void checkCamera(const Camera& c, const std::string& file) {
  const bool ok = c.perspective ? c.yfovRadians > 0 && c.yfovRadians < kPiF && c.znear >= 0
                                : c.ymag != 0 && std::isfinite(c.ymag);
  float sum = 0.0f;
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) sum += c.worldFromCamera[i][j];
  if (!ok || !std::isfinite(sum) || glm::determinant(glm::mat3(c.worldFromCamera)) == 0.0f)
    throw Error(
        fmt::format("{}: camera \"{}\" has an unusable projection or transform", file, c.name));
}

std::string quotedNames(const std::vector<Camera>& cameras) {
  std::string names;
  for (const Camera& c : cameras) names += (names.empty() ? "\"" : ", \"") + c.name + "\"";
  return names;
}

// The camera the options ask for, and how to describe it in a log line.
Camera chooseCamera(const Scene& scene, const RenderOptions& options, float aspect,
                    std::string& description) {
  const std::string& file = scene.sourcePath;
  if (!options.camera.empty()) {
    for (const Camera& c : scene.cameras)
      if (c.name == options.camera) {
        description = fmt::format("glTF camera \"{}\"", c.name);
        return c;
      }
    throw Error(fmt::format("{}: no camera named \"{}\"; {}", file, options.camera,
                            scene.cameras.empty() ? std::string("the file has no cameras")
                                                  : "the file has " + quotedNames(scene.cameras)));
  }
  if (options.autoCamera || scene.cameras.empty()) {
    description = options.autoCamera
                      ? "automatic camera framing the scene bounds"
                      : "automatic camera framing the scene bounds (the file has no camera)";
    return frameSceneCamera(scene, aspect);
  }
  const Camera& first = scene.cameras.front();
  description =
      fmt::format("glTF camera \"{}\" (the first of {})", first.name, scene.cameras.size());
  return first;
}

// One clipped triangle on the sample grid.
struct ScreenTriangle {
  glm::dvec2 p[3];
  double key[3], weight[3];
  glm::vec3 bary[3];  // each corner's barycentric coordinates in the source triangle
  std::uint32_t triangle = 0;
  int x0 = 0, y0 = 0, x1 = -1, y1 = -1;  // samples it may cover, inclusive
};

struct ClipVertex {
  glm::vec3 view;
  glm::vec3 bary;
};

// Sets up triangle t: back-face culling, near-plane clipping (one or two triangles), projection.
// Returns how many of out[0..1] it filled.
int setUpTriangle(const Scene& scene, std::uint32_t t, const std::vector<glm::vec3>& viewPos,
                  const Projection& proj, ScreenTriangle out[2]) {
  if (scene.triangleDegenerate[t]) return 0;
  const glm::uvec3& tri = scene.triangles[t];
  const ClipVertex corners[3] = {
      {viewPos[tri.x], {1, 0, 0}}, {viewPos[tri.y], {0, 1, 0}}, {viewPos[tri.z], {0, 0, 1}}};
  if (!scene.materials[scene.triangleMaterial[t]].doubleSided) {
    // Counter-clockwise is the front; the camera sits at the view-space origin.
    const glm::dvec3 a(corners[0].view), b(corners[1].view), c(corners[2].view);
    const glm::dvec3 n = glm::cross(b - a, c - a);
    const bool front = proj.perspective ? glm::dot(n, a) < 0.0 : n.z > 0.0;
    if (!front) return 0;
  }
  // Sutherland-Hodgman against z = -znear. The crossing is always computed from the inside
  // vertex towards the outside one, so the two triangles sharing a clipped edge agree on it.
  const float plane = -proj.znear;
  auto inside = [&](const ClipVertex& v) { return v.view.z <= plane; };
  ClipVertex poly[4];
  int count = 0;
  for (int i = 0; i < 3; ++i) {
    const ClipVertex& cur = corners[i];
    const ClipVertex& next = corners[(i + 1) % 3];
    if (inside(cur)) poly[count++] = cur;
    if (inside(cur) != inside(next)) {
      const ClipVertex& in = inside(cur) ? cur : next;
      const ClipVertex& outside = inside(cur) ? next : cur;
      const float s = (plane - in.view.z) / (outside.view.z - in.view.z);
      ClipVertex v{in.view + s * (outside.view - in.view), in.bary + s * (outside.bary - in.bary)};
      v.view.z = plane;
      poly[count++] = v;
    }
  }
  int made = 0;
  for (int k = 1; k + 1 < count; ++k) {
    ScreenTriangle& st = out[made];
    const ClipVertex* v[3] = {&poly[0], &poly[k], &poly[k + 1]};
    for (int i = 0; i < 3; ++i) {
      st.p[i] = proj.toGrid(v[i]->view);
      st.key[i] = proj.depthKey(v[i]->view);
      st.weight[i] = proj.weight(v[i]->view);
      st.bary[i] = v[i]->bary;
    }
    const glm::dvec2 e1 = st.p[1] - st.p[0], e2 = st.p[2] - st.p[0];
    const double area = e1.x * e2.y - e1.y * e2.x;
    if (!(std::abs(area) > 0.0) || !std::isfinite(area)) continue;
    if (area < 0) {  // rasterize every triangle with the same orientation
      std::swap(st.p[1], st.p[2]);
      std::swap(st.key[1], st.key[2]);
      std::swap(st.weight[1], st.weight[2]);
      std::swap(st.bary[1], st.bary[2]);
    }
    const double lo[2] = {std::min({st.p[0].x, st.p[1].x, st.p[2].x}),
                          std::min({st.p[0].y, st.p[1].y, st.p[2].y})};
    const double hi[2] = {std::max({st.p[0].x, st.p[1].x, st.p[2].x}),
                          std::max({st.p[0].y, st.p[1].y, st.p[2].y})};
    // Sample i has its centre at i + 0.5.
    st.x0 = static_cast<int>(std::max(0.0, std::ceil(lo[0] - 0.5)));
    st.y0 = static_cast<int>(std::max(0.0, std::ceil(lo[1] - 0.5)));
    st.x1 = static_cast<int>(std::min(proj.width - 1.0, std::floor(hi[0] - 0.5)));
    st.y1 = static_cast<int>(std::min(proj.height - 1.0, std::floor(hi[1] - 0.5)));
    if (st.x0 > st.x1 || st.y0 > st.y1) continue;
    st.triangle = t;
    ++made;
  }
  return made;
}

struct SampleGrid {
  int width = 0, height = 0;
  std::vector<float> depthKey;  // larger is nearer
  std::vector<SampleHit> hits;
};

// Calls visit(sample, depthKey, bary) for every sample of the grid inside `st` and the tile
// [tx0, tx1] x [ty0, ty1], with the perspective-correct barycentrics in the source triangle.
template <typename Visit>
void forEachCoveredSample(const ScreenTriangle& st, int gridWidth, int tx0, int ty0, int tx1,
                          int ty1, Visit visit) {
  const int x0 = std::max(st.x0, tx0), x1 = std::min(st.x1, tx1);
  const int y0 = std::max(st.y0, ty0), y1 = std::min(st.y1, ty1);
  const glm::dvec2 e01 = st.p[1] - st.p[0], e12 = st.p[2] - st.p[1], e20 = st.p[0] - st.p[2];
  const double area = e01.x * (st.p[2].y - st.p[0].y) - e01.y * (st.p[2].x - st.p[0].x);
  for (int y = y0; y <= y1; ++y) {
    const double py = y + 0.5;
    for (int x = x0; x <= x1; ++x) {
      const double px = x + 0.5;
      // Edge functions: each is twice the area of the sub-triangle opposite one corner.
      const double w0 = e12.x * (py - st.p[1].y) - e12.y * (px - st.p[1].x);
      const double w1 = e20.x * (py - st.p[2].y) - e20.y * (px - st.p[2].x);
      const double w2 = e01.x * (py - st.p[0].y) - e01.y * (px - st.p[0].x);
      if (w0 < 0 || w1 < 0 || w2 < 0) continue;
      const double l0 = w0 / area, l1 = w1 / area, l2 = w2 / area;
      const auto key = static_cast<float>(l0 * st.key[0] + l1 * st.key[1] + l2 * st.key[2]);
      const double q0 = l0 * st.weight[0], q1 = l1 * st.weight[1], q2 = l2 * st.weight[2];
      const double sum = q0 + q1 + q2;
      const glm::vec3 bary =
          glm::vec3(glm::dvec3(st.bary[0]) * (q0 / sum) + glm::dvec3(st.bary[1]) * (q1 / sum) +
                    glm::dvec3(st.bary[2]) * (q2 / sum));
      visit(static_cast<std::size_t>(y) * gridWidth + x, key, bary);
    }
  }
}

// A sample of a BLEND triangle in front of the opaque surface there.
struct BlendFragment {
  std::uint32_t sample;
  float depthKey;
  std::uint32_t order;  // the triangle's place in the set-up list: ties keep file order
  SampleHit hit;
};

struct Tile {
  int x0, y0, x1, y1;  // samples, inclusive
};

// Rasterizes one tile: the opaque and masked triangles of its bin into the z-buffer, in order;
// then the fragments of its blended triangles in front of that, sorted per sample from far to
// near (an exact, order-independent transparency).
void rasterizeTile(const std::vector<ScreenTriangle>& triangles,
                   const std::vector<std::uint32_t>& bin, const std::vector<std::uint8_t>& blended,
                   const Tile& tile, const Shader& shader, SampleGrid& grid,
                   std::vector<BlendFragment>& fragments) {
  for (std::uint32_t index : bin) {
    if (blended[index]) continue;
    const ScreenTriangle& st = triangles[index];
    forEachCoveredSample(st, grid.width, tile.x0, tile.y0, tile.x1, tile.y1,
                         [&](std::size_t s, float key, const glm::vec3& bary) {
                           if (!(key > grid.depthKey[s]) || !shader.keeps(st.triangle, bary))
                             return;
                           grid.depthKey[s] = key;
                           grid.hits[s] = {static_cast<std::int32_t>(st.triangle), bary.y, bary.z};
                         });
  }
  for (std::uint32_t index : bin) {
    if (!blended[index]) continue;
    const ScreenTriangle& st = triangles[index];
    forEachCoveredSample(
        st, grid.width, tile.x0, tile.y0, tile.x1, tile.y1,
        [&](std::size_t s, float key, const glm::vec3& bary) {
          if (!(key > grid.depthKey[s])) return;
          fragments.push_back({static_cast<std::uint32_t>(s),
                               key,
                               index,
                               {static_cast<std::int32_t>(st.triangle), bary.y, bary.z}});
        });
  }
  std::sort(fragments.begin(), fragments.end(), [](const BlendFragment& a, const BlendFragment& b) {
    if (a.sample != b.sample) return a.sample < b.sample;
    if (a.depthKey != b.depthKey) return a.depthKey < b.depthKey;  // far first
    return a.order < b.order;
  });
}

// The barycentric coordinates, in triangle t's plane, of the point the camera sees at grid
// position (gx, gy): where the ray through it meets the plane. Outside the triangle they are
// its linear extension, which is what texture footprints need.
glm::dvec3 baryOnPlane(const Scene& scene, const std::vector<glm::vec3>& viewPos,
                       const Projection& proj, std::uint32_t t, double gx, double gy) {
  const double ndcX = gx / proj.width * 2.0 - 1.0, ndcY = 1.0 - gy / proj.height * 2.0;
  const glm::dvec3 origin =
      proj.perspective ? glm::dvec3(0.0) : glm::dvec3(ndcX / proj.scaleX, ndcY / proj.scaleY, 0.0);
  const glm::dvec3 direction = proj.perspective
                                   ? glm::dvec3(ndcX / proj.scaleX, ndcY / proj.scaleY, -1.0)
                                   : glm::dvec3(0.0, 0.0, -1.0);
  const glm::uvec3& tri = scene.triangles[t];
  const glm::dvec3 a(viewPos[tri.x]), b(viewPos[tri.y]), c(viewPos[tri.z]);
  const glm::dvec3 n = glm::cross(b - a, c - a);
  const double distance = glm::dot(n, a - origin) / glm::dot(n, direction);
  const glm::dvec3 p = origin + distance * direction;
  const double nn = glm::dot(n, n);
  const double beta = glm::dot(glm::cross(p - a, c - a), n) / nn;
  const double gamma = glm::dot(glm::cross(b - a, p - a), n) / nn;
  return {1.0 - beta - gamma, beta, gamma};
}

// The footprint of a sample at (x, y) of the grid: the change of its barycentrics to the next
// sample along x and along y. A grazing plane, which no ray to a neighbour meets, gets an
// infinite one (the smallest mip level).
renderer::Footprint footprintOf(const Scene& scene, const std::vector<glm::vec3>& viewPos,
                                const Projection& proj, std::uint32_t t, int x, int y) {
  const glm::dvec3 here = baryOnPlane(scene, viewPos, proj, t, x + 0.5, y + 0.5);
  const glm::dvec3 dx = baryOnPlane(scene, viewPos, proj, t, x + 1.5, y + 0.5) - here;
  const glm::dvec3 dy = baryOnPlane(scene, viewPos, proj, t, x + 0.5, y + 1.5) - here;
  renderer::Footprint f{glm::vec3(dx), glm::vec3(dy)};
  const float inf = std::numeric_limits<float>::infinity();
  if (!std::isfinite(f.dx.x + f.dx.y + f.dx.z + f.dy.x + f.dy.y + f.dy.z))
    f = {glm::vec3(inf), glm::vec3(inf)};
  return f;
}

struct ShadingContext {
  const Scene& scene;
  const std::vector<glm::vec3>& viewPos;
  const Projection& proj;
  const Shader& shader;
};

// The linear value of every sample of a tile: the opaque surface, with the blended fragments
// in front of it composited over it ("over", by base-colour alpha). Marks covered samples.
void shadeTile(const Tile& tile, const SampleGrid& grid,
               const std::vector<BlendFragment>& fragments, const ShadingContext& context,
               std::vector<glm::vec3>& values, std::vector<std::uint8_t>& covered) {
  auto valueOf = [&](const SampleHit& h, std::size_t s) {
    const auto t = static_cast<std::uint32_t>(h.triangle);
    const int x = static_cast<int>(s % static_cast<std::size_t>(grid.width));
    const int y = static_cast<int>(s / static_cast<std::size_t>(grid.width));
    return context.shader.shade(t, glm::vec3(1.0f - h.b1 - h.b2, h.b1, h.b2),
                                footprintOf(context.scene, context.viewPos, context.proj, t, x, y));
  };
  for (int y = tile.y0; y <= tile.y1; ++y)
    for (int x = tile.x0; x <= tile.x1; ++x) {
      const std::size_t s = static_cast<std::size_t>(y) * grid.width + x;
      if (grid.hits[s].triangle < 0) continue;
      values[s] = valueOf(grid.hits[s], s);
      covered[s] = 1;
    }
  for (const BlendFragment& f : fragments) {
    const glm::vec3 bary(1.0f - f.hit.b1 - f.hit.b2, f.hit.b1, f.hit.b2);
    const float alpha = context.shader.opacity(static_cast<std::uint32_t>(f.hit.triangle), bary);
    values[f.sample] = glm::mix(values[f.sample], valueOf(f.hit, f.sample), alpha);
    covered[f.sample] = 1;
  }
}

}  // namespace

namespace renderer {

// The exposure (stops) that shows the log-average luminance of the lit samples as mid grey
// (0.18), as a camera's auto exposure would; samples without light do not count. Summed per
// row, then in row order, so that it does not depend on threads.
float autoExposure(const std::vector<glm::vec3>& values, const std::vector<std::uint8_t>& covered,
                   int width, int height) {
  std::vector<double> rowLogSum(static_cast<std::size_t>(height), 0.0);
  std::vector<std::size_t> rowCount(static_cast<std::size_t>(height), 0);
  tbb::parallel_for(0, height, [&](int y) {
    for (std::size_t s = static_cast<std::size_t>(y) * width, end = s + width; s < end; ++s) {
      const double level = luminance(glm::dvec3(values[s]));
      if (!covered[s] || !(level > 0.0) || !std::isfinite(level)) continue;
      rowLogSum[static_cast<std::size_t>(y)] += std::log(level);
      ++rowCount[static_cast<std::size_t>(y)];
    }
  });
  double logSum = 0.0;
  std::size_t count = 0;
  for (int y = 0; y < height; ++y) {
    logSum += rowLogSum[static_cast<std::size_t>(y)];
    count += rowCount[static_cast<std::size_t>(y)];
  }
  if (count == 0) return 0.0f;
  const double stops = std::log2(0.18) - logSum / static_cast<double>(count) / std::log(2.0);
  return static_cast<float>(std::clamp(stops, -32.0, 32.0));
}

void resolveSamples(const std::vector<glm::vec3>& values, const std::vector<std::uint8_t>& covered,
                    int ss, const Shader& shader, float exposureScale, RenderResult& result) {
  // A box filter over each pixel's ss x ss samples.
  const int width = result.width, height = result.height, gridWidth = width * ss;
  const std::size_t pixels = static_cast<std::size_t>(width) * height;
  result.linear.assign(pixels, glm::vec3(0.0f));
  result.display.assign(pixels, glm::vec3(0.0f));
  result.coverage.assign(pixels, 0.0f);
  const float perSample = 1.0f / static_cast<float>(ss * ss);
  tbb::parallel_for(0, height, [&](int y) {
    for (int x = 0; x < width; ++x) {
      glm::vec3 linear(0.0f), display(0.0f);
      int hits = 0;
      for (int sy = 0; sy < ss; ++sy)
        for (int sx = 0; sx < ss; ++sx) {
          const std::size_t s = static_cast<std::size_t>(y * ss + sy) * gridWidth + x * ss + sx;
          if (!covered[s]) continue;
          linear += values[s];
          display += shader.display(values[s], exposureScale);
          ++hits;
        }
      const std::size_t p = static_cast<std::size_t>(y) * width + x;
      result.linear[p] = linear * perSample;
      result.display[p] = display * perSample;
      result.coverage[p] = static_cast<float>(hits) * perSample;
    }
  });
}

}  // namespace renderer

namespace {

RenderResult renderInArena(const Scene& scene, const RenderOptions& options) {
  RenderResult result;
  result.width = options.width;
  result.height = options.height;
  renderer::chooseRenderCamera(scene, options, result);
  const Shader shader(scene, options, result.warnings);

  const int ss = options.supersample;
  SampleGrid grid;
  grid.width = options.width * ss;
  grid.height = options.height * ss;
  const std::size_t sampleCount = static_cast<std::size_t>(grid.width) * grid.height;
  grid.depthKey.assign(sampleCount, -std::numeric_limits<float>::infinity());
  grid.hits.assign(sampleCount, SampleHit{});
  const Projection proj = makeProjection(result.camera, grid.width, grid.height);

  const glm::mat4 viewFromWorld = viewFromWorldOf(result.camera);
  std::vector<glm::vec3> viewPos(scene.vertexCount());
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, viewPos.size(), 4096), [&](const auto& r) {
    for (std::size_t v = r.begin(); v != r.end(); ++v)
      viewPos[v] = glm::vec3(viewFromWorld * glm::vec4(scene.positions[v], 1.0f));
  });

  const auto triangleCount = static_cast<std::uint32_t>(scene.triangleCount());
  std::vector<std::vector<ScreenTriangle>> chunks((triangleCount + kSetUpChunk - 1) / kSetUpChunk);
  tbb::parallel_for(std::size_t(0), chunks.size(), [&](std::size_t c) {
    const auto first = static_cast<std::uint32_t>(c * kSetUpChunk);
    const std::uint32_t last = std::min(triangleCount, first + kSetUpChunk);
    for (std::uint32_t t = first; t < last; ++t) {
      ScreenTriangle made[2];
      const int count = setUpTriangle(scene, t, viewPos, proj, made);
      chunks[c].insert(chunks[c].end(), made, made + count);
    }
  });
  std::vector<ScreenTriangle> triangles;
  for (std::vector<ScreenTriangle>& chunk : chunks) {
    triangles.insert(triangles.end(), chunk.begin(), chunk.end());
    chunk = {};
  }

  std::vector<std::uint8_t> blended(triangles.size());
  for (std::size_t i = 0; i < triangles.size(); ++i)
    blended[i] = scene.materials[scene.triangleMaterial[triangles[i].triangle]].alphaMode ==
                 AlphaMode::Blend;

  const int tilesX = (grid.width + kTileSize - 1) / kTileSize;
  const int tilesY = (grid.height + kTileSize - 1) / kTileSize;
  std::vector<std::vector<std::uint32_t>> bins(static_cast<std::size_t>(tilesX) * tilesY);
  for (std::uint32_t i = 0; i < triangles.size(); ++i) {
    const ScreenTriangle& st = triangles[i];
    for (int ty = st.y0 / kTileSize; ty <= st.y1 / kTileSize; ++ty)
      for (int tx = st.x0 / kTileSize; tx <= st.x1 / kTileSize; ++tx)
        bins[static_cast<std::size_t>(ty) * tilesX + tx].push_back(i);
  }
  // Rasterize and shade each tile; every visible sample is shaded once.
  std::vector<glm::vec3> values(sampleCount, glm::vec3(0.0f));
  std::vector<std::uint8_t> covered(sampleCount, 0);
  tbb::parallel_for(std::size_t(0), bins.size(), [&](std::size_t index) {
    const int tx = static_cast<int>(index % tilesX), ty = static_cast<int>(index / tilesX);
    const Tile tile{tx * kTileSize, ty * kTileSize, std::min(grid.width, (tx + 1) * kTileSize) - 1,
                    std::min(grid.height, (ty + 1) * kTileSize) - 1};
    std::vector<BlendFragment> fragments;
    rasterizeTile(triangles, bins[index], blended, tile, shader, grid, fragments);
    shadeTile(tile, grid, fragments, ShadingContext{scene, viewPos, proj, shader}, values, covered);
  });
  result.exposure = options.exposure;
  if (options.autoExposure && shader.toneMapped())
    result.exposure = renderer::autoExposure(values, covered, grid.width, grid.height);
  const float exposureScale = std::exp2(result.exposure);

  renderer::resolveSamples(values, covered, ss, shader, exposureScale, result);
  return result;
}

}  // namespace

Camera frameSceneCamera(const Scene& scene, float aspect) {
  glm::vec3 lo, hi;
  scene.bounds(lo, hi);
  const glm::vec3 centre = 0.5f * (lo + hi);
  const glm::vec3 towardsEye = glm::normalize(glm::vec3(0.6f, 0.5f, 1.0f));
  const glm::vec3 right = glm::normalize(glm::cross(glm::vec3(0.0f, 1.0f, 0.0f), towardsEye));
  const glm::vec3 up = glm::cross(towardsEye, right);
  // Close enough to fill the view, far enough that every corner of the bounds lies inside it
  // (5% in from the border): corner (x, y, z) in the camera's basis, z towards the eye, seen
  // from distance d projects to x / (d - z), so d >= z + |x| / tan(half angle).
  const float tanY = 0.95f * std::tan(0.5f * kAutoFovRadians), tanX = tanY * aspect;
  float distance = 0.0f;
  for (int k = 0; k < 8; ++k) {
    const glm::vec3 c =
        glm::vec3((k & 1) ? hi.x : lo.x, (k & 2) ? hi.y : lo.y, (k & 4) ? hi.z : lo.z) - centre;
    const float x = glm::dot(c, right), y = glm::dot(c, up), z = glm::dot(c, towardsEye);
    distance = std::max({distance, z + std::abs(x) / tanX, z + std::abs(y) / tanY});
  }
  if (!(distance > 0.0f) || !std::isfinite(distance)) distance = 1.0f;  // an empty or flat scene
  Camera c;
  c.name = "auto";
  c.perspective = true;
  c.yfovRadians = kAutoFovRadians;
  const float radius = 0.5f * glm::length(hi - lo);
  // In front of every corner, and never zero: at least this fraction of the distance, which
  // keeps the depth buffer's precision.
  constexpr float kMinNearFraction = 1e-4f;
  c.znear = std::max(distance - radius, kMinNearFraction * distance);
  c.zfar = distance + radius;
  c.worldFromCamera = glm::inverse(
      glm::lookAt(centre + distance * towardsEye, centre, glm::vec3(0.0f, 1.0f, 0.0f)));
  return c;
}

glm::vec3 projectToImage(const Camera& camera, int width, int height, const glm::vec3& world) {
  const Projection proj = makeProjection(camera, width, height);
  const glm::vec3 view(viewFromWorldOf(camera) * glm::vec4(world, 1.0f));
  const glm::dvec2 p = proj.toGrid(view);
  return glm::vec3(static_cast<float>(p.x), static_cast<float>(p.y), -view.z);
}

namespace renderer {

RenderOptions checkedRenderOptions(const Scene& scene, const RenderOptions& requested) {
  RenderOptions options = requested;
  if (options.height == 0 && options.width >= 1) {
    // The height follows the glTF camera's aspect ratio when it has one, else 4:3.
    std::string unused;
    float aspect = 4.0f / 3.0f;
    if (!options.autoCamera && !scene.cameras.empty()) {
      const Camera c = chooseCamera(scene, options, aspect, unused);
      if (c.perspective && c.aspectRatio > 0 && std::isfinite(c.aspectRatio))
        aspect = c.aspectRatio;
    }
    options.height = std::max(1, static_cast<int>(std::lround(options.width / aspect)));
  }
  if (options.width < 1 || options.height < 1 || options.width > 16384 || options.height > 16384)
    throw OptionsError("RenderOptions::width",
                       fmt::format("RenderOptions::width x height {}x{} is not within "
                                   "1x1..16384x16384",
                                   options.width, options.height));
  if (options.supersample < 1 || options.supersample > 8)
    throw OptionsError(
        "RenderOptions::supersample",
        fmt::format("RenderOptions::supersample {} is not within 1..8", options.supersample));
  const double samples = static_cast<double>(options.width) * options.height * options.supersample *
                         options.supersample;
  if (samples > kMaxSamples)
    throw OptionsError(
        "RenderOptions::supersample",
        fmt::format("render: {}x{} pixels with {}x{} samples each is more than {} million samples",
                    options.width, options.height, options.supersample, options.supersample,
                    kMaxSamples / 1000000));
  if (!std::isfinite(options.exposure))
    throw OptionsError("RenderOptions::exposure", "RenderOptions::exposure must be finite");
  return options;
}

void chooseRenderCamera(const Scene& scene, const RenderOptions& options, RenderResult& result) {
  const float aspect = static_cast<float>(options.width) / static_cast<float>(options.height);
  result.camera = chooseCamera(scene, options, aspect, result.cameraDescription);
  checkCamera(result.camera, scene.sourcePath);
  if (result.camera.perspective && result.camera.aspectRatio > 0 &&
      std::abs(result.camera.aspectRatio / aspect - 1.0f) > 0.01f)
    result.warnings.push_back(fmt::format(
        "camera \"{}\" has aspect ratio {:.3f}, the image {:.3f}; its vertical field of view is "
        "kept",
        result.camera.name, result.camera.aspectRatio, aspect));
}

CameraRays::CameraRays(const Camera& camera, int gridWidth, int gridHeight)
    : worldFromView_(glm::inverse(viewFromWorldOf(camera))) {
  const Projection p = makeProjection(camera, gridWidth, gridHeight);
  perspective_ = p.perspective;
  scaleX_ = p.scaleX;
  scaleY_ = p.scaleY;
  width_ = p.width;
  height_ = p.height;
  znear_ = p.znear;
}

void CameraRays::at(double gx, double gy, glm::vec3& origin, glm::vec3& direction,
                    float& tNear) const {
  // Projection::toGrid inverted, as baryOnPlane does.
  const double ndcX = gx / width_ * 2.0 - 1.0, ndcY = 1.0 - gy / height_ * 2.0;
  const glm::dvec3 o =
      perspective_ ? glm::dvec3(0.0) : glm::dvec3(ndcX / scaleX_, ndcY / scaleY_, 0.0);
  const glm::dvec3 d =
      perspective_ ? glm::dvec3(ndcX / scaleX_, ndcY / scaleY_, -1.0) : glm::dvec3(0.0, 0.0, -1.0);
  const double length = glm::length(d);
  // The near plane z = -znear lies at distance znear x |d| along the unit direction.
  tNear = static_cast<float>(znear_ * length);
  origin = glm::vec3(worldFromView_ * glm::vec4(glm::vec3(o), 1.0f));
  direction = glm::normalize(glm::vec3(worldFromView_ * glm::vec4(glm::vec3(d / length), 0.0f)));
}

}  // namespace renderer

RenderResult render(const Scene& scene, const RenderOptions& requested) {
  const RenderOptions options = renderer::checkedRenderOptions(scene, requested);
  if (options.threads > 0) {
    tbb::task_arena arena(options.threads);
    return arena.execute([&] { return renderInArena(scene, options); });
  }
  return renderInArena(scene, options);
}

}  // namespace lightbake
