// lightbake_bench: helpers for bench/unwrap_bench.py.
//
//   lightbake_bench dump SCENE OUT.bin
//       Loads SCENE with lightbake::loadScene and writes its world-space triangles, one mesh per
//       primitive instance, for the xatlas side (bench/xatlas_run.mjs). Triangles that lightbake
//       calls degenerate are left out, so both tools see the same set.
//   lightbake_bench measure SCENE UVS.bin PADDING OUT.json
//       Reads the light-map UVs that xatlas made (written by bench/xatlas_run.mjs) and measures
//       them with lightbake::measureAtlas, the same code that fills lightbake's report.json.
//   lightbake_bench measure-lightmap UNWRAPPED.glb TEXELS_PER_UNIT PADDING OUT.json
//       Measures the light-map UVs (TEXCOORD_1) of a file lightbake wrote, at PADDING (through
//       lightbake::atlasFromLightmapUVs): with the padding one more than the packer's, its
//       violations show the gap between charts is no wider than asked.
//   lightbake_bench census SCENE TEXELS_PER_UNIT [--no-contact-cuts] [--max-stretch S]
//                          [--max-deviation D]
//       Prints how the charts split up: by size, planar or LSCM, against the mesh's connected
//       pieces (a lower bound on the charts), how many pieces contact cuts hid, and the atlas's
//       density CV and stretch (UnwrapOptions' per-chart bounds as given).
//   lightbake_bench city TRIANGLES OUT.glb [SEED]
//       Writes an architectural test scene (a city of buildings with slabs, walls with windows,
//       partitions with doors, stairs, columns, roofs) of about TRIANGLES triangles.
//
// Binary formats (little-endian):
//   dump:  "LBDUMP01", u32 meshCount, u32 sceneTriangles; per mesh: u32 vertexCount,
//          u32 triangleCount, f32 positions[3v], f32 normals[3v], u32 indices[3t] (mesh-local),
//          u32 sceneTriangle[t].
//   uvs:   "LBXUVS01", u32 sceneTriangles, u32 pages, u32 width, u32 height, u32 charts; per
//          scene triangle: i32 chart (-1: not charted), i32 page, f32 uv[6] (in [0,1] of the page).
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <map>
#include <random>
#include <stdexcept>
#include <string>
#include <tuple>
#include <vector>

#include <glm/glm.hpp>
#include <glm/gtc/matrix_transform.hpp>

#include <lightbake/lightbake.h>

namespace {

template <typename T>
void put(std::ofstream& out, const T& v) {
  out.write(reinterpret_cast<const char*>(&v), sizeof(T));
}
template <typename T>
void putVec(std::ofstream& out, const std::vector<T>& v) {
  out.write(reinterpret_cast<const char*>(v.data()),
            static_cast<std::streamsize>(v.size() * sizeof(T)));
}
template <typename T>
T get(std::ifstream& in) {
  T v{};
  in.read(reinterpret_cast<char*>(&v), sizeof(T));
  if (!in) throw std::runtime_error("truncated file");
  return v;
}

int dump(const std::string& scenePath, const std::string& outPath) {
  const lightbake::Scene scene = lightbake::loadScene(scenePath);
  std::ofstream out(outPath, std::ios::binary);
  if (!out) throw std::runtime_error("cannot write " + outPath);
  out.write("LBDUMP01", 8);
  put<std::uint32_t>(out, static_cast<std::uint32_t>(scene.instances.size()));
  put<std::uint32_t>(out, static_cast<std::uint32_t>(scene.triangles.size()));
  std::size_t written = 0;
  for (const lightbake::PrimitiveInstance& inst : scene.instances) {
    // Only the vertices that non-degenerate triangles use, renumbered densely.
    std::vector<std::int64_t> remap(inst.vertexCount, -1);
    std::vector<float> pos, nrm;
    std::vector<std::uint32_t> idx, tri;
    for (std::uint32_t t = inst.firstTriangle; t < inst.firstTriangle + inst.triangleCount; ++t) {
      if (scene.triangleDegenerate[t]) continue;
      for (int k = 0; k < 3; ++k) {
        const std::uint32_t g = scene.triangles[t][k];
        if (g < inst.firstVertex || g >= inst.firstVertex + inst.vertexCount)
          throw std::runtime_error("triangle outside its instance's vertex range");
        std::int64_t& r = remap[g - inst.firstVertex];
        if (r < 0) {
          r = static_cast<std::int64_t>(pos.size() / 3);
          for (int c = 0; c < 3; ++c) {
            pos.push_back(scene.positions[g][c]);
            nrm.push_back(scene.normals[g][c]);
          }
        }
        idx.push_back(static_cast<std::uint32_t>(r));
      }
      tri.push_back(t);
    }
    put<std::uint32_t>(out, static_cast<std::uint32_t>(pos.size() / 3));
    put<std::uint32_t>(out, static_cast<std::uint32_t>(tri.size()));
    putVec(out, pos);
    putVec(out, nrm);
    putVec(out, idx);
    putVec(out, tri);
    written += tri.size();
  }
  std::fprintf(stderr, "%s: %zu instances, %zu of %zu triangles (degenerate ones left out)\n",
               outPath.c_str(), scene.instances.size(), written, scene.triangles.size());
  return 0;
}

void writeStats(const lightbake::AtlasStats& s, std::size_t dropped, const std::string& outPath);

int measure(const std::string& scenePath, const std::string& uvPath, int padding,
            const std::string& outPath) {
  lightbake::Scene scene = lightbake::loadScene(scenePath);
  std::ifstream in(uvPath, std::ios::binary);
  if (!in) throw std::runtime_error("cannot read " + uvPath);
  char magic[8];
  in.read(magic, 8);
  if (!in || std::memcmp(magic, "LBXUVS01", 8) != 0) throw std::runtime_error("not a UV file");
  const auto n = get<std::uint32_t>(in);
  const auto pages = get<std::uint32_t>(in);
  const auto width = get<std::uint32_t>(in);
  const auto height = get<std::uint32_t>(in);
  const auto charts = get<std::uint32_t>(in);
  if (n != scene.triangles.size()) throw std::runtime_error("triangle count differs from scene");

  lightbake::Atlas atlas;
  atlas.pages.assign(std::max<std::uint32_t>(pages, 1),
                     lightbake::PageSize{static_cast<int>(width), static_cast<int>(height)});
  atlas.charts.charts.resize(charts);
  atlas.charts.chartOfTriangle.assign(n, -1);
  atlas.uvs.cornerUVs.assign(3 * static_cast<std::size_t>(n), glm::vec2(0.0f));
  atlas.uvs.trianglePage.assign(n, 0);
  std::size_t dropped = 0;  // non-degenerate for lightbake, but left out of every chart by xatlas
  for (std::uint32_t t = 0; t < n; ++t) {
    const auto chart = get<std::int32_t>(in);
    const auto page = get<std::int32_t>(in);
    for (int k = 0; k < 3; ++k) {
      const float u = get<float>(in), v = get<float>(in);
      atlas.uvs.cornerUVs[3 * t + k] = glm::vec2(u, v);
    }
    if (chart >= 0 && (page < 0 || page >= static_cast<std::int32_t>(atlas.pages.size())))
      throw std::runtime_error("page index out of range");
    atlas.charts.chartOfTriangle[t] = chart;
    atlas.uvs.trianglePage[t] = chart >= 0 ? page : 0;
    if (chart < 0 && !scene.triangleDegenerate[t]) {
      ++dropped;
      scene.triangleDegenerate[t] = 1;  // keep them out of density and stretch
    }
  }
  writeStats(lightbake::measureAtlas(scene, atlas, padding), dropped, outPath);
  return 0;
}

void writeStats(const lightbake::AtlasStats& s, std::size_t dropped, const std::string& outPath) {
  std::FILE* f = std::fopen(outPath.c_str(), "w");
  if (!f) throw std::runtime_error("cannot write " + outPath);
  std::fprintf(f,
               "{\"charts\": %zu, \"pages\": %zu, \"pageTexels\": %lld, \"utilization\": %.9g,\n"
               " \"density\": {\"meanTexelsPerUnit\": %.9g, \"coefficientOfVariation\": %.9g},\n"
               " \"stretch\": {\"mean\": %.9g, \"max\": %.9g}, \"seamLengthRatio\": %.9g,\n"
               " \"overlappingTexels\": %lld, \"paddingViolations\": %lld, \"uvsOutside\": %lld,\n"
               " \"degenerateTriangles\": %zu, \"droppedByXatlas\": %zu,\n"
               " \"hidden\": {\"triangles\": %lld, \"area\": %.9g}}\n",
               s.charts, s.pages, s.pageTexels, s.utilization, s.densityMean, s.densityCV,
               s.stretchMean, s.stretchMax, s.seamLengthRatio, s.overlappingTexels,
               s.paddingViolations, s.uvsOutside, s.degenerateTriangles, dropped, s.hiddenTriangles,
               s.hiddenArea);
  std::fclose(f);
}

int measureLightmap(const std::string& path, float texelsPerUnit, int padding,
                    const std::string& outPath) {
  const lightbake::Scene scene = lightbake::loadScene(path);
  lightbake::PackOptions options;
  options.padding = padding;
  options.pow2 = false;
  options.maxSize = 16384;
  lightbake::AtlasStats stats;
  lightbake::atlasFromLightmapUVs(scene, texelsPerUnit, options, &stats);
  writeStats(stats, 0, outPath);
  return 0;
}

// ---------------------------------------------------------------------------------------------
// The city generator. Each building is one mesh (flat-shaded: four vertices per box face) placed
// by a node with a translation and a rotation about +Y, so the importer's transforms are used.

struct MeshBuilder {
  std::vector<float> pos, nrm;
  std::vector<std::uint32_t> idx;
  glm::vec3 lo{1e30f}, hi{-1e30f};

  std::size_t triangles() const { return idx.size() / 3; }

  void quad(glm::vec3 a, glm::vec3 b, glm::vec3 c, glm::vec3 d, glm::vec3 n) {
    const auto base = static_cast<std::uint32_t>(pos.size() / 3);
    for (const glm::vec3& p : {a, b, c, d}) {
      pos.insert(pos.end(), {p.x, p.y, p.z});
      nrm.insert(nrm.end(), {n.x, n.y, n.z});
      lo = glm::min(lo, p);
      hi = glm::max(hi, p);
    }
    idx.insert(idx.end(), {base, base + 1, base + 2, base, base + 2, base + 3});
  }

  // Axis-aligned box [l, h], outward-facing, counter-clockwise.
  void box(glm::vec3 l, glm::vec3 h) {
    if (h.x - l.x <= 1e-4f || h.y - l.y <= 1e-4f || h.z - l.z <= 1e-4f) return;
    quad({h.x, l.y, l.z}, {h.x, h.y, l.z}, {h.x, h.y, h.z}, {h.x, l.y, h.z}, {1, 0, 0});
    quad({l.x, l.y, l.z}, {l.x, l.y, h.z}, {l.x, h.y, h.z}, {l.x, h.y, l.z}, {-1, 0, 0});
    quad({l.x, h.y, l.z}, {l.x, h.y, h.z}, {h.x, h.y, h.z}, {h.x, h.y, l.z}, {0, 1, 0});
    quad({l.x, l.y, l.z}, {h.x, l.y, l.z}, {h.x, l.y, h.z}, {l.x, l.y, h.z}, {0, -1, 0});
    quad({l.x, l.y, h.z}, {h.x, l.y, h.z}, {h.x, h.y, h.z}, {l.x, h.y, h.z}, {0, 0, 1});
    quad({l.x, l.y, l.z}, {l.x, h.y, l.z}, {h.x, h.y, l.z}, {h.x, l.y, l.z}, {0, 0, -1});
  }

  // Vertical cylinder (smooth sides, flat caps).
  void cylinder(glm::vec3 base, float radius, float height, int segments) {
    const auto first = static_cast<std::uint32_t>(pos.size() / 3);
    const float twoPi = 6.28318530718f;
    for (int i = 0; i < segments; ++i) {
      const float a = twoPi * static_cast<float>(i) / static_cast<float>(segments);
      const glm::vec3 n(std::cos(a), 0.0f, -std::sin(a));
      for (float y : {0.0f, height}) {
        const glm::vec3 p = base + glm::vec3(radius * n.x, y, radius * n.z);
        pos.insert(pos.end(), {p.x, p.y, p.z});
        nrm.insert(nrm.end(), {n.x, n.y, n.z});
        lo = glm::min(lo, p);
        hi = glm::max(hi, p);
      }
    }
    for (int i = 0; i < segments; ++i) {
      const std::uint32_t a0 = first + 2 * i, a1 = a0 + 1;
      const std::uint32_t b0 = first + 2 * ((i + 1) % segments), b1 = b0 + 1;
      idx.insert(idx.end(), {a0, b0, b1, a0, b1, a1});
    }
    for (int cap = 0; cap < 2; ++cap) {  // fans with their own flat-normal vertices
      const float y = cap ? height : 0.0f;
      const glm::vec3 n(0.0f, cap ? 1.0f : -1.0f, 0.0f);
      const auto c0 = static_cast<std::uint32_t>(pos.size() / 3);
      for (int i = 0; i < segments; ++i) {
        const float a = twoPi * static_cast<float>(i) / static_cast<float>(segments);
        const glm::vec3 p = base + glm::vec3(radius * std::cos(a), y, -radius * std::sin(a));
        pos.insert(pos.end(), {p.x, p.y, p.z});
        nrm.insert(nrm.end(), {n.x, n.y, n.z});
      }
      for (int i = 1; i + 1 < segments; ++i) {
        if (cap)
          idx.insert(idx.end(), {c0, c0 + i, c0 + i + 1});
        else
          idx.insert(idx.end(), {c0, c0 + i + 1, c0 + i});
      }
    }
  }
};

// A wall along X from x0 to x1 (at z in [z0, z0 + t]), from y0 to y0 + h, with `windows`
// openings (sill at 0.9 m, head at 2.2 m above y0) or one door when windows < 0.
void wallX(MeshBuilder& m, float x0, float x1, float z0, float t, float y0, float h, int windows) {
  if (windows == 0) {
    m.box({x0, y0, z0}, {x1, y0 + h, z0 + t});
    return;
  }
  const bool door = windows < 0;
  const int count = door ? 1 : windows;
  const float len = x1 - x0;
  const float openW = door ? 0.9f : std::min(1.4f, len / (2.0f * count + 1.0f));
  const float pier = (len - count * openW) / static_cast<float>(count + 1);
  const float sill = door ? 0.0f : 0.9f, head = 2.2f;
  float x = x0;
  for (int i = 0; i < count; ++i) {
    m.box({x, y0, z0}, {x + pier, y0 + h, z0 + t});
    x += pier;
    if (sill > 0) m.box({x, y0, z0}, {x + openW, y0 + sill, z0 + t});
    m.box({x, y0 + head, z0}, {x + openW, y0 + h, z0 + t});
    x += openW;
  }
  m.box({x, y0, z0}, {x1, y0 + h, z0 + t});
}

// The same along Z (at x in [x0, x0 + t]).
void wallZ(MeshBuilder& m, float z0, float z1, float x0, float t, float y0, float h, int windows) {
  MeshBuilder tmp;
  wallX(tmp, z0, z1, x0, t, y0, h, windows);
  // Swap x and z of every vertex; that mirrors, so reverse the winding too.
  for (std::size_t i = 0; i < tmp.pos.size(); i += 3) {
    std::swap(tmp.pos[i], tmp.pos[i + 2]);
    std::swap(tmp.nrm[i], tmp.nrm[i + 2]);
  }
  const auto base = static_cast<std::uint32_t>(m.pos.size() / 3);
  m.pos.insert(m.pos.end(), tmp.pos.begin(), tmp.pos.end());
  m.nrm.insert(m.nrm.end(), tmp.nrm.begin(), tmp.nrm.end());
  for (std::size_t i = 0; i < tmp.idx.size(); i += 3) {
    m.idx.insert(m.idx.end(), {base + tmp.idx[i], base + tmp.idx[i + 2], base + tmp.idx[i + 1]});
  }
  for (std::size_t i = 0; i < tmp.pos.size(); i += 3) {
    const glm::vec3 p(tmp.pos[i], tmp.pos[i + 1], tmp.pos[i + 2]);
    m.lo = glm::min(m.lo, p);
    m.hi = glm::max(m.hi, p);
  }
}

void building(MeshBuilder& m, std::mt19937& rng, float w, float d, int floors) {
  const float fh = 3.0f, slab = 0.25f, t = 0.25f;
  std::uniform_int_distribution<int> win(2, 5);
  const int wx = win(rng), wz = win(rng);
  for (int f = 0; f < floors; ++f) {
    const float y = f * fh;
    m.box({0, y, 0}, {w, y + slab, d});  // floor slab
    const float y1 = y + slab, h = fh - slab;
    const int doorOrWin = f == 0 ? -1 : wx;
    wallX(m, 0, w, 0, t, y1, h, doorOrWin);   // front (door on the ground floor)
    wallX(m, 0, w, d - t, t, y1, h, wx);      // back
    wallZ(m, t, d - t, 0, t, y1, h, wz);      // left
    wallZ(m, t, d - t, w - t, t, y1, h, wz);  // right
    // Partitions with doors: one across, one along.
    wallX(m, t, w * 0.6f, d * 0.5f, 0.12f, y1, h, -1);
    wallZ(m, t, d * 0.5f, w * 0.6f, 0.12f, y1, h, -1);
    // A straight stair in the back-right corner: 14 steps up to the next floor.
    const int steps = 14;
    const float run = 0.28f, sw = 1.1f, rise = fh / steps;
    const float sx = w - t - sw, sz = d - t - 0.3f - steps * run;
    for (int s = 0; s < steps && f + 1 < floors; ++s)
      m.box({sx, y1 + s * rise - slab, sz + s * run},
            {sx + sw, y1 + (s + 1) * rise - slab, sz + (s + 1) * run});
    // Columns.
    for (float cx : {w * 0.3f, w * 0.6f})
      for (float cz : {d * 0.3f, d * 0.7f}) m.cylinder({cx, y1, cz}, 0.2f, h, 16);
  }
  // Roof slab and a parapet.
  const float top = floors * fh;
  m.box({0, top, 0}, {w, top + slab, d});
  wallX(m, 0, w, 0, t, top + slab, 0.9f, 0);
  wallX(m, 0, w, d - t, t, top + slab, 0.9f, 0);
  wallZ(m, t, d - t, 0, t, top + slab, 0.9f, 0);
  wallZ(m, t, d - t, w - t, t, top + slab, 0.9f, 0);
  // A water tank on the roof.
  m.cylinder({w * 0.5f, top + slab, d * 0.5f}, 1.2f, 2.0f, 24);
}

int city(std::size_t target, const std::string& outPath, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> size(9.0f, 16.0f), jitter(-1.5f, 1.5f), angle(-0.3f, 0.3f);
  std::uniform_int_distribution<int> floorsOf(2, 10);
  std::vector<MeshBuilder> meshes;
  std::vector<glm::vec3> translations;
  std::vector<float> yaw;
  std::size_t total = 0;
  const float cell = 24.0f;  // block pitch, metres
  int i = 0;
  while (total < target) {
    // Lay buildings along a square spiral of blocks around the origin.
    int gx = 0, gz = 0;
    {
      // Enumerate the cells of a (2k+1)x(2k+1) grid in order of rings.
      int k = 0, idx = i;
      while (idx >= (2 * k + 1) * (2 * k + 1)) ++k;
      const int inner = (2 * k - 1) * (2 * k - 1);
      int r = k == 0 ? 0 : idx - inner;
      if (k == 0) {
        gx = 0;
        gz = 0;
      } else {
        const int side = 2 * k;
        const int s = r / side, o = r % side;
        if (s == 0) {
          gx = -k + o;
          gz = -k;
        } else if (s == 1) {
          gx = k;
          gz = -k + o;
        } else if (s == 2) {
          gx = k - o;
          gz = k;
        } else {
          gx = -k;
          gz = k - o;
        }
      }
    }
    MeshBuilder m;
    const float w = size(rng), d = size(rng);
    building(m, rng, w, d, floorsOf(rng));
    total += m.triangles();
    translations.emplace_back(gx * cell + jitter(rng) - w * 0.5f, 0.0f,
                              gz * cell + jitter(rng) - d * 0.5f);
    yaw.push_back(angle(rng));
    meshes.push_back(std::move(m));
    ++i;
  }

  // Binary chunk: per mesh positions, normals, indices.
  std::vector<std::uint8_t> bin;
  auto append = [&](const void* p, std::size_t n) {
    const auto* b = static_cast<const std::uint8_t*>(p);
    bin.insert(bin.end(), b, b + n);
    while (bin.size() % 4) bin.push_back(0);
  };
  std::string bufferViews, accessors, meshesJson, nodes, sceneNodes;
  int view = 0;
  for (std::size_t k = 0; k < meshes.size(); ++k) {
    const MeshBuilder& m = meshes[k];
    const std::size_t vc = m.pos.size() / 3;
    auto addView = [&](const void* p, std::size_t n, int target) {
      const std::size_t off = bin.size();
      append(p, n);
      char buf[160];
      std::snprintf(buf, sizeof buf,
                    "%s{\"buffer\":0,\"byteOffset\":%zu,\"byteLength\":%zu,\"target\":%d}",
                    view ? "," : "", off, n, target);
      bufferViews += buf;
      return view++;
    };
    const int vp = addView(m.pos.data(), m.pos.size() * 4, 34962);
    const int vn = addView(m.nrm.data(), m.nrm.size() * 4, 34962);
    const int vi = addView(m.idx.data(), m.idx.size() * 4, 34963);
    char buf[640];
    std::snprintf(buf, sizeof buf,
                  "%s{\"bufferView\":%d,\"componentType\":5126,\"count\":%zu,\"type\":\"VEC3\","
                  "\"min\":[%.9g,%.9g,%.9g],\"max\":[%.9g,%.9g,%.9g]},"
                  "{\"bufferView\":%d,\"componentType\":5126,\"count\":%zu,\"type\":\"VEC3\"},"
                  "{\"bufferView\":%d,\"componentType\":5125,\"count\":%zu,\"type\":\"SCALAR\"}",
                  k ? "," : "", vp, vc, m.lo.x, m.lo.y, m.lo.z, m.hi.x, m.hi.y, m.hi.z, vn, vc, vi,
                  m.idx.size());
    accessors += buf;
    const std::size_t a = 3 * k;
    std::snprintf(buf, sizeof buf,
                  "%s{\"name\":\"building_%zu\",\"primitives\":[{\"attributes\":{\"POSITION\":%zu,"
                  "\"NORMAL\":%zu},\"indices\":%zu,\"material\":%d}]}",
                  k ? "," : "", k, a, a + 1, a + 2, static_cast<int>(k % 3));
    meshesJson += buf;
    const float h = 0.5f * yaw[k];
    std::snprintf(buf, sizeof buf,
                  "%s{\"name\":\"building_%zu\",\"mesh\":%zu,\"translation\":[%.9g,%.9g,%.9g],"
                  "\"rotation\":[0,%.9g,0,%.9g]}",
                  k ? "," : "", k, k, translations[k].x, translations[k].y, translations[k].z,
                  std::sin(h), std::cos(h));
    nodes += buf;
    sceneNodes += (k ? "," : "") + std::to_string(k);
  }
  std::string json =
      "{\"asset\":{\"version\":\"2.0\",\"generator\":\"lightbake_bench city\"},"
      "\"scene\":0,\"scenes\":[{\"nodes\":[" +
      sceneNodes +
      "]}],"
      "\"nodes\":[" +
      nodes + "],\"meshes\":[" + meshesJson +
      "],"
      "\"materials\":["
      "{\"name\":\"concrete\",\"pbrMetallicRoughness\":{\"baseColorFactor\":[0.6,0.6,0.6,1]}},"
      "{\"name\":\"brick\",\"pbrMetallicRoughness\":{\"baseColorFactor\":[0.7,0.35,0.25,1]}},"
      "{\"name\":\"plaster\",\"pbrMetallicRoughness\":{\"baseColorFactor\":[0.9,0.88,0.8,1]}}],"
      "\"accessors\":[" +
      accessors + "],\"bufferViews\":[" + bufferViews +
      "],"
      "\"buffers\":[{\"byteLength\":" +
      std::to_string(bin.size()) + "}]}";
  while (json.size() % 4) json += ' ';
  std::ofstream out(outPath, std::ios::binary);
  if (!out) throw std::runtime_error("cannot write " + outPath);
  const std::uint32_t total32 = static_cast<std::uint32_t>(12 + 8 + json.size() + 8 + bin.size());
  put<std::uint32_t>(out, 0x46546C67u);  // glTF
  put<std::uint32_t>(out, 2u);
  put<std::uint32_t>(out, total32);
  put<std::uint32_t>(out, static_cast<std::uint32_t>(json.size()));
  put<std::uint32_t>(out, 0x4E4F534Au);  // JSON
  out.write(json.data(), static_cast<std::streamsize>(json.size()));
  put<std::uint32_t>(out, static_cast<std::uint32_t>(bin.size()));
  put<std::uint32_t>(out, 0x004E4942u);  // BIN
  out.write(reinterpret_cast<const char*>(bin.data()), static_cast<std::streamsize>(bin.size()));
  if (!out) throw std::runtime_error("write failed: " + outPath);
  std::fprintf(stderr, "%s: %zu buildings, %zu triangles, %zu bytes\n", outPath.c_str(),
               meshes.size(), total, static_cast<std::size_t>(total32));
  return 0;
}

// How the charts of a scene split up: by size in triangles, planar or LSCM, and against the
// connected pieces of its meshes (triangles joined through edges whose two ends have the same
// positions, per (node, mesh)): a chart never spans two pieces, so their count bounds the charts
// from below.
int census(const std::string& path, lightbake::UnwrapOptions options, bool cuts) {
  lightbake::Scene scene = lightbake::loadScene(path);
  const float texelsPerUnit = options.texelsPerUnit;
  lightbake::ContactCuts c;
  if (cuts) c = lightbake::cutAtContacts(scene, options);
  const lightbake::Charts charts = lightbake::unwrap(scene, options);
  // Pieces: union-find over triangles sharing an edge by exact positions, per (node, mesh).
  std::vector<std::uint32_t> parent(scene.triangles.size());
  for (std::uint32_t t = 0; t < parent.size(); ++t) parent[t] = t;
  auto find = [&](std::uint32_t x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  std::map<std::tuple<int, int, std::array<float, 6>>, std::uint32_t> edgeOwner;
  for (std::uint32_t t = 0; t < scene.triangles.size(); ++t) {
    if (scene.triangleDegenerate[t]) continue;
    const lightbake::PrimitiveInstance& inst = scene.instances[scene.triangleInstance[t]];
    for (int e = 0; e < 3; ++e) {
      glm::vec3 a = scene.positions[scene.triangles[t][e]];
      glm::vec3 b = scene.positions[scene.triangles[t][(e + 1) % 3]];
      if (std::tie(b.x, b.y, b.z) < std::tie(a.x, a.y, a.z)) std::swap(a, b);
      auto [it, fresh] = edgeOwner.emplace(
          std::make_tuple(inst.node, inst.mesh, std::array<float, 6>{a.x, a.y, a.z, b.x, b.y, b.z}),
          t);
      if (!fresh) parent[find(t)] = find(it->second);
    }
  }
  std::size_t pieces = 0, pieceTriangles1 = 0;
  std::map<std::uint32_t, std::size_t> pieceSize;
  for (std::uint32_t t = 0; t < parent.size(); ++t)
    if (!scene.triangleDegenerate[t] &&
        scene.instances[scene.triangleInstance[t]].receiveLightmap &&
        !(t < scene.triangleHidden.size() && scene.triangleHidden[t]))
      ++pieceSize[find(t)];
  pieces = pieceSize.size();
  for (const auto& [root, n] : pieceSize) pieceTriangles1 += n == 1;
  // Charts that are a whole piece cannot grow without joining pieces.
  std::size_t whole = 0, planar = 0;
  const std::size_t buckets[] = {1, 2, 4, 8, 16, 64, 256, SIZE_MAX};
  std::size_t inBucket[8] = {}, planarInBucket[8] = {};
  for (const lightbake::Chart& chart : charts.charts) {
    planar += chart.planar;
    const std::size_t n = chart.triangles.size();
    int k = 0;
    while (n > buckets[k]) ++k;
    ++inBucket[k];
    planarInBucket[k] += chart.planar;
    whole += pieceSize[find(chart.triangles[0])] == n;
  }
  std::printf("%s at %g texels/m%s: %zu charts (%zu planar, %zu LSCM), %zu hidden pieces\n",
              path.c_str(), texelsPerUnit, cuts ? ", contact cuts" : "", charts.charts.size(),
              planar, charts.charts.size() - planar, static_cast<std::size_t>(c.hiddenPieces));
  std::printf("mesh pieces %zu (of one triangle: %zu); charts that are a whole piece: %zu\n",
              pieces, pieceTriangles1, whole);
  std::printf("charts by triangles:");
  for (int k = 0; k < 8; ++k)
    std::printf(" <=%s: %zu (%zu planar)",
                buckets[k] == SIZE_MAX ? "inf" : std::to_string(buckets[k]).c_str(), inBucket[k],
                planarInBucket[k]);
  std::printf("\n");
  lightbake::PackOptions po;
  po.pow2 = false;
  po.maxSize = 4096;
  po.maxPages = 64;
  const lightbake::AtlasStats st =
      lightbake::measureAtlas(scene, lightbake::pack(scene, charts, po), po.padding);
  std::printf("density CV %.4f, stretch mean %.4f (max %.3f), seam ratio %.3f, hidden area %.4g\n",
              st.densityCV, st.stretchMean, st.stretchMax, st.seamLengthRatio, st.hiddenArea);
  return 0;
}

// census SCENE TEXELS_PER_UNIT [--no-contact-cuts] [--max-stretch S] [--max-deviation D]
int censusCommand(int argc, char** argv) {
  lightbake::UnwrapOptions options;
  options.texelsPerUnit = std::stof(argv[3]);
  bool cuts = true;
  for (int k = 4; k < argc; ++k) {
    const std::string flag = argv[k];
    if (flag == "--no-contact-cuts") {
      cuts = false;
    } else if (flag == "--max-stretch" && k + 1 < argc) {
      options.maxStretch = std::stof(argv[++k]);
    } else if (flag == "--max-deviation" && k + 1 < argc) {
      options.maxDensityDeviation = std::stof(argv[++k]);
    } else {
      throw std::runtime_error("census: unknown flag " + flag);
    }
  }
  return census(argv[2], options, cuts);
}

int usage() {
  std::fprintf(
      stderr,
      "usage: lightbake_bench dump SCENE OUT.bin\n"
      "       lightbake_bench measure SCENE UVS.bin PADDING OUT.json\n"
      "       lightbake_bench measure-lightmap UNWRAPPED.glb TEXELS_PER_UNIT PADDING OUT.json\n"
      "       lightbake_bench city TRIANGLES OUT.glb [SEED]\n"
      "       lightbake_bench census SCENE TEXELS_PER_UNIT [--no-contact-cuts] [--max-stretch S]\n"
      "                              [--max-deviation D]\n");
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    const std::string cmd = argc > 1 ? argv[1] : "";
    if (cmd == "dump" && argc == 4) return dump(argv[2], argv[3]);
    if (cmd == "measure" && argc == 6)
      return measure(argv[2], argv[3], std::stoi(argv[4]), argv[5]);
    if (cmd == "measure-lightmap" && argc == 6)
      return measureLightmap(argv[2], std::stof(argv[3]), std::stoi(argv[4]), argv[5]);
    if (cmd == "city" && (argc == 4 || argc == 5))
      return city(std::stoull(argv[2]), argv[3],
                  argc == 5 ? static_cast<unsigned>(std::stoul(argv[4])) : 1u);
    if (cmd == "census" && argc >= 4) return censusCommand(argc, argv);
    return usage();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "lightbake_bench: %s\n", e.what());
    return 1;
  }
}
