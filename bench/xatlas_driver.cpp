// Native xatlas for bench/atlas_vs_xatlas.py: runs xatlas (../shared/peers/xatlas, compiled into
// this driver by the script, never into lightbake) on the triangles `lightbake_bench dump` wrote,
// and writes the UVs it made for `lightbake_bench measure`.
//
//   xatlas_driver DUMP.bin UVS_OUT.bin TEXELS_PER_UNIT PADDING RESOLUTION BRUTE_FORCE
//
// One xatlas mesh per dumped primitive instance (32-bit indices, so no mesh is cut), with its
// vertex normals; chart options are xatlas's defaults. PackOptions: texelsPerUnit, padding,
// resolution (0: one tight atlas), bilinear on, bruteForce as given, the rest its defaults. xatlas
// runs its own thread pool on every core (std::thread::hardware_concurrency).
//
// Prints one JSON object: chart and atlas counts, atlas size, xatlas's own per-atlas utilization,
// the seconds of AddMesh, ComputeCharts and PackCharts (steady_clock around each call) and the
// peak RSS of this process (getrusage). Checks that every output corner maps back (Vertex::xref)
// to its input vertex, and fails otherwise.
#include <sys/resource.h>

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "xatlas.h"

namespace {

struct Instance {
  std::vector<float> positions, normals;
  std::vector<std::uint32_t> indices, sceneTriangle;
};

template <typename T>
T get(std::ifstream& in) {
  T v{};
  in.read(reinterpret_cast<char*>(&v), sizeof(T));
  if (!in) throw std::runtime_error("truncated dump");
  return v;
}

template <typename T>
std::vector<T> getVec(std::ifstream& in, std::size_t n) {
  std::vector<T> v(n);
  in.read(reinterpret_cast<char*>(v.data()), static_cast<std::streamsize>(n * sizeof(T)));
  if (!in) throw std::runtime_error("truncated dump");
  return v;
}

template <typename T>
void put(std::ofstream& out, const T& v) {
  out.write(reinterpret_cast<const char*>(&v), sizeof(T));
}

double seconds(std::chrono::steady_clock::time_point a, std::chrono::steady_clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

int run(int argc, char** argv) {
  if (argc != 7) {
    std::fprintf(stderr,
                 "usage: xatlas_driver DUMP.bin UVS_OUT.bin TEXELS_PER_UNIT PADDING RESOLUTION "
                 "BRUTE_FORCE\n");
    return 2;
  }
  std::ifstream in(argv[1], std::ios::binary);
  if (!in) throw std::runtime_error(std::string("cannot read ") + argv[1]);
  char magic[8];
  in.read(magic, 8);
  if (!in || std::memcmp(magic, "LBDUMP01", 8) != 0)
    throw std::runtime_error(std::string(argv[1]) + ": not a lightbake_bench dump");
  const auto instanceCount = get<std::uint32_t>(in);
  const auto sceneTriangles = get<std::uint32_t>(in);
  std::vector<Instance> instances(instanceCount);
  for (Instance& inst : instances) {
    const auto vc = get<std::uint32_t>(in), tc = get<std::uint32_t>(in);
    inst.positions = getVec<float>(in, 3 * std::size_t(vc));
    inst.normals = getVec<float>(in, 3 * std::size_t(vc));
    inst.indices = getVec<std::uint32_t>(in, 3 * std::size_t(tc));
    inst.sceneTriangle = getVec<std::uint32_t>(in, tc);
  }

  xatlas::Atlas* atlas = xatlas::Create();
  std::vector<std::uint32_t> meshOfInstance;  // xatlas mesh index of each non-empty instance
  const auto t0 = std::chrono::steady_clock::now();
  for (const Instance& inst : instances) {
    if (inst.sceneTriangle.empty()) continue;
    xatlas::MeshDecl decl;
    decl.vertexPositionData = inst.positions.data();
    decl.vertexPositionStride = 3 * sizeof(float);
    decl.vertexNormalData = inst.normals.data();
    decl.vertexNormalStride = 3 * sizeof(float);
    decl.vertexCount = static_cast<std::uint32_t>(inst.positions.size() / 3);
    decl.indexData = inst.indices.data();
    decl.indexCount = static_cast<std::uint32_t>(inst.indices.size());
    decl.indexFormat = xatlas::IndexFormat::UInt32;
    const xatlas::AddMeshError e = xatlas::AddMesh(atlas, decl);
    if (e != xatlas::AddMeshError::Success)
      throw std::runtime_error(std::string("AddMesh: ") + xatlas::StringForEnum(e));
    meshOfInstance.push_back(static_cast<std::uint32_t>(&inst - instances.data()));
  }
  xatlas::AddMeshJoin(atlas);
  const auto t1 = std::chrono::steady_clock::now();
  xatlas::ComputeCharts(atlas, xatlas::ChartOptions());
  const auto t2 = std::chrono::steady_clock::now();
  xatlas::PackOptions po;
  po.texelsPerUnit = std::strtof(argv[3], nullptr);
  po.padding = static_cast<std::uint32_t>(std::atoi(argv[4]));
  po.resolution = static_cast<std::uint32_t>(std::atoi(argv[5]));
  po.bilinear = true;
  po.bruteForce = std::atoi(argv[6]) != 0;
  xatlas::PackCharts(atlas, po);
  const auto t3 = std::chrono::steady_clock::now();

  // Per scene triangle: chart, page, UVs in [0,1] of the page.
  const std::uint32_t pages = atlas->atlasCount > 0 ? atlas->atlasCount : 1;
  std::vector<std::int32_t> chart(sceneTriangles, -1), page(sceneTriangles, 0);
  std::vector<float> uv(6 * std::size_t(sceneTriangles), 0.0f);
  const float w = static_cast<float>(atlas->width), h = static_cast<float>(atlas->height);
  for (std::uint32_t m = 0; m < atlas->meshCount; ++m) {
    const xatlas::Mesh& out = atlas->meshes[m];
    const Instance& inst = instances[meshOfInstance[m]];
    if (out.indexCount != inst.indices.size()) throw std::runtime_error("index count differs");
    for (std::size_t f = 0; f < inst.sceneTriangle.size(); ++f) {
      const std::uint32_t t = inst.sceneTriangle[f];
      for (int k = 0; k < 3; ++k) {
        const xatlas::Vertex& v = out.vertexArray[out.indexArray[3 * f + k]];
        if (v.xref != inst.indices[3 * f + k]) throw std::runtime_error("xref does not map back");
        if (v.chartIndex < 0) continue;
        chart[t] = v.chartIndex;
        page[t] = v.atlasIndex;
        uv[6 * t + 2 * k] = v.uv[0] / w;
        uv[6 * t + 2 * k + 1] = v.uv[1] / h;
      }
    }
  }
  std::ofstream out(argv[2], std::ios::binary);
  if (!out) throw std::runtime_error(std::string("cannot write ") + argv[2]);
  out.write("LBXUVS01", 8);
  put<std::uint32_t>(out, sceneTriangles);
  put<std::uint32_t>(out, pages);
  put<std::uint32_t>(out, atlas->width);
  put<std::uint32_t>(out, atlas->height);
  put<std::uint32_t>(out, atlas->chartCount);
  for (std::uint32_t t = 0; t < sceneTriangles; ++t) {
    put(out, chart[t]);
    put(out, page[t]);
    for (int k = 0; k < 6; ++k) put(out, uv[6 * t + k]);
  }
  out.close();
  if (!out) throw std::runtime_error(std::string("cannot write ") + argv[2]);

  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  std::printf(
      "{\"meshes\": %u, \"chartCount\": %u, \"atlasCount\": %u, \"width\": %u, "
      "\"height\": %u, \"utilization\": [",
      atlas->meshCount, atlas->chartCount, atlas->atlasCount, atlas->width, atlas->height);
  for (std::uint32_t a = 0; a < pages; ++a)
    std::printf("%s%.6f", a ? ", " : "", atlas->utilization ? atlas->utilization[a] : 0.0f);
  std::printf(
      "], \"addMeshSeconds\": %.6f, \"computeChartsSeconds\": %.6f, "
      "\"packChartsSeconds\": %.6f, \"peakRssMiB\": %.1f, \"threads\": %u}\n",
      seconds(t0, t1), seconds(t1, t2), seconds(t2, t3), ru.ru_maxrss / 1024.0,
      std::thread::hardware_concurrency());
  xatlas::Destroy(atlas);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "xatlas_driver: %s\n", e.what());
    return 1;
  }
}
