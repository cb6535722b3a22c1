// Error against time of the bake: unwrap -> pack -> bake -> cleanLightmaps in-process, the
// light map read bilinearly at fixed surface points (their TEXCOORD_1), compared with a
// converged reference bake of the same atlas. bench/bake_vs_blender.py drives it.
//
// usage:
//   bake_error_bench texels SCENE TPU
//       covered texels of the atlas at TPU texels per unit (no bake)
//   bake_error_bench points SCENE TPU COUNT POINT_SEED OUT.txt
//       writes the fixed points: "x y z nx ny nz triangle duplicate" per line (world space,
//       geometric normal), area-weighted over non-emissive, non-degenerate triangles, seeded
//   bake_error_bench reference SCENE TPU COUNT POINT_SEED BOUNCES SAMPLES SEED OUT.txt [SKY]
//       bakes with denoise off (the rest of cleanLightmaps on) and writes, per point,
//       "valid r g b" (E/pi, bilinear at the point's light-map UV; valid = none of the four
//       texels read is covered and inside geometry)
//   bake_error_bench curve SCENE TPU COUNT POINT_SEED BOUNCES REF.txt SAMPLES,... DENOISE,...
//                    REPEAT [SKY] [SEED]
//       for each sample count: bake REPEAT times (seed SEED, default 1), each bake cleaned once
//       per denoise setting (off, on) on its own copy; fastest times kept. Prints one JSON
//       object per line and setting: bakeSeconds (BakeStats::seconds, what report.json calls
//       bake.seconds), postSeconds (cleanLightmaps), seconds = their sum, rays, and the RMSE
//       at the valid points relative to the reference's mean
//   bake_error_bench compare REF_A.txt REF_B.txt
//       RMSE of A against B at the points valid in both, relative to B's mean
// Every bake uses all cores (TBB default); the result is the same for any thread count.
#include <sys/resource.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <lightbake/lightbake.h>

using namespace lightbake;

namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

struct Point {
  glm::vec3 position, normal;
  std::int32_t triangle = -1;
  bool duplicate = false;  // its triangle has the same three corner positions as another
  glm::vec2 uv{0.0f};      // light-map UV in [0,1] of its page (origin top left, as glTF)
  int page = 0;
};

struct Setup {
  Scene scene;
  Atlas atlas;
};

Setup prepare(const char* path, float tpu) {
  Setup s{loadScene(path), {}};
  UnwrapOptions uo;
  uo.texelsPerUnit = tpu;
  s.atlas = pack(s.scene, unwrap(s.scene, uo), PackOptions{});
  return s;
}

std::vector<Point> fixedPoints(const Setup& s, int count, std::uint64_t seed) {
  const Scene& scene = s.scene;
  std::vector<double> cumulative;
  std::vector<std::int32_t> which;
  double total = 0.0;
  for (std::size_t t = 0; t < scene.triangles.size(); ++t) {
    if (scene.triangleDegenerate[t]) continue;
    const Material& m = scene.materials[scene.triangleMaterial[t]];
    if (glm::dot(m.emission(), glm::vec3(1.0f)) > 0.0f) continue;  // lights are not measured
    const glm::uvec3 tri = scene.triangles[t];
    const double area =
        0.5 * glm::length(glm::cross(scene.positions[tri[1]] - scene.positions[tri[0]],
                                     scene.positions[tri[2]] - scene.positions[tri[0]]));
    total += area;
    cumulative.push_back(total);
    which.push_back(static_cast<std::int32_t>(t));
  }
  // Triangles repeated with the same corners (the Cornell OBJ's "Bottom Face" quads repeat a
  // side face's vertices): coincident faces, which ray tracers treat differently.
  std::vector<std::uint8_t> duplicate(scene.triangles.size(), 0);
  {
    std::vector<std::pair<std::array<float, 9>, std::size_t>> keys;
    for (std::size_t t = 0; t < scene.triangles.size(); ++t) {
      if (scene.triangleDegenerate[t]) continue;
      std::array<glm::vec3, 3> c{scene.positions[scene.triangles[t][0]],
                                 scene.positions[scene.triangles[t][1]],
                                 scene.positions[scene.triangles[t][2]]};
      std::sort(c.begin(), c.end(), [](const glm::vec3& a, const glm::vec3& b) {
        return a.x != b.x ? a.x < b.x : a.y != b.y ? a.y < b.y : a.z < b.z;
      });
      std::array<float, 9> k{};
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j)
          k[static_cast<std::size_t>(3 * i + j)] = c[static_cast<std::size_t>(i)][j];
      keys.emplace_back(k, t);
    }
    std::sort(keys.begin(), keys.end());
    for (std::size_t i = 1; i < keys.size(); ++i)
      if (keys[i].first == keys[i - 1].first)
        duplicate[keys[i].second] = duplicate[keys[i - 1].second] = 1;
  }
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  std::vector<Point> points;
  points.reserve(static_cast<std::size_t>(count));
  for (int i = 0; i < count; ++i) {
    const double pick = u01(rng) * total;
    const std::size_t k = static_cast<std::size_t>(std::min<std::ptrdiff_t>(
        std::lower_bound(cumulative.begin(), cumulative.end(), pick) - cumulative.begin(),
        static_cast<std::ptrdiff_t>(cumulative.size()) - 1));
    const std::int32_t t = which[k];
    double a = u01(rng), b = u01(rng);
    if (a + b > 1.0) a = 1.0 - a, b = 1.0 - b;
    const float w1 = static_cast<float>(a), w2 = static_cast<float>(b), w0 = 1.0f - w1 - w2;
    const glm::uvec3 tri = scene.triangles[static_cast<std::size_t>(t)];
    Point p;
    p.triangle = t;
    p.duplicate = duplicate[static_cast<std::size_t>(t)] != 0;
    p.position =
        w0 * scene.positions[tri[0]] + w1 * scene.positions[tri[1]] + w2 * scene.positions[tri[2]];
    p.normal = glm::normalize(glm::cross(scene.positions[tri[1]] - scene.positions[tri[0]],
                                         scene.positions[tri[2]] - scene.positions[tri[0]]));
    const glm::vec2* uv = &s.atlas.uvs.cornerUVs[3 * static_cast<std::size_t>(t)];
    p.uv = w0 * uv[0] + w1 * uv[1] + w2 * uv[2];
    p.page = s.atlas.uvs.trianglePage.empty()
                 ? 0
                 : s.atlas.uvs.trianglePage[static_cast<std::size_t>(t)];
    points.push_back(p);
  }
  return points;
}

struct Lookup {
  glm::vec3 value{0.0f};
  bool valid = true;
};

// Bilinear at the point's UV over the page (clamped to the page), as a renderer reads it.
Lookup lookup(const LightmapPage& page, glm::vec2 uv) {
  const float fx = uv.x * static_cast<float>(page.width) - 0.5f;
  const float fy = uv.y * static_cast<float>(page.height) - 0.5f;
  const float x0f = std::floor(fx), y0f = std::floor(fy);
  const float tx = fx - x0f, ty = fy - y0f;
  const int x0 = static_cast<int>(x0f), y0 = static_cast<int>(y0f);
  Lookup out;
  glm::vec3 v[4];
  for (int k = 0; k < 4; ++k) {
    const int x = std::clamp(x0 + (k & 1), 0, page.width - 1);
    const int y = std::clamp(y0 + (k >> 1), 0, page.height - 1);
    const std::size_t i = static_cast<std::size_t>(y) * page.width + x;
    v[k] = page.irradianceOverPi[i];
    if (page.covered[i] && !page.valid.empty() && !page.valid[i]) out.valid = false;
  }
  out.value = glm::mix(glm::mix(v[0], v[1], tx), glm::mix(v[2], v[3], tx), ty);
  return out;
}

std::vector<Lookup> measure(const BakeResult& baked, const std::vector<Point>& points) {
  std::vector<Lookup> out;
  out.reserve(points.size());
  for (const Point& p : points)
    out.push_back(lookup(baked.pages[static_cast<std::size_t>(p.page)], p.uv));
  return out;
}

std::vector<Lookup> readValues(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot read " + path);
  std::vector<Lookup> out;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream s(line);
    int valid = 0;
    Lookup l;
    s >> valid >> l.value.r >> l.value.g >> l.value.b;
    l.valid = valid != 0;
    out.push_back(l);
  }
  return out;
}

void writeValues(const std::string& path, const std::vector<Lookup>& values,
                 const std::string& header) {
  std::ofstream out(path);
  out << "# " << header << "\n# valid r g b (E/pi)\n";
  char buf[128];
  for (const Lookup& l : values) {
    std::snprintf(buf, sizeof buf, "%d %.9g %.9g %.9g\n", l.valid ? 1 : 0, l.value.r, l.value.g,
                  l.value.b);
    out << buf;
  }
}

struct PointError {
  double rmse = 0.0, mean = 0.0, relative = 0.0;
  std::size_t points = 0;
};

// RMSE over points valid in both and over the three channels, relative to the reference mean.
PointError rmse(const std::vector<Lookup>& a, const std::vector<Lookup>& ref) {
  PointError e;
  for (std::size_t i = 0; i < std::min(a.size(), ref.size()); ++i) {
    if (!a[i].valid || !ref[i].valid) continue;
    const glm::vec3 d = a[i].value - ref[i].value;
    e.rmse += glm::dot(d, d) / 3.0;
    e.mean += (ref[i].value.r + ref[i].value.g + ref[i].value.b) / 3.0;
    ++e.points;
  }
  const double n = static_cast<double>(e.points ? e.points : 1);
  e.rmse = std::sqrt(e.rmse / n);
  e.mean /= n;
  e.relative = e.mean > 0 ? e.rmse / e.mean : 0.0;
  return e;
}

std::uint64_t coveredTexels(const Atlas& atlas, const Scene& scene) {
  std::uint64_t n = 0;
  for (const TexelSamples& s : rasterizeTexels(scene, atlas))
    for (std::int32_t t : s.triangle) n += t >= 0 ? 1 : 0;
  return n;
}

double cpuSeconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
         1e-6 * static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

long peakRssKiB() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_maxrss;
}

std::vector<int> intList(const char* text) {
  std::vector<int> out;
  std::stringstream s(text);
  std::string item;
  while (std::getline(s, item, ',')) out.push_back(std::atoi(item.c_str()));
  return out;
}

int usage() {
  std::fprintf(stderr,
               "usage: bake_error_bench texels SCENE TPU\n"
               "       bake_error_bench points SCENE TPU COUNT POINT_SEED OUT.txt\n"
               "       bake_error_bench reference SCENE TPU COUNT POINT_SEED BOUNCES SAMPLES SEED "
               "OUT.txt [SKY]\n"
               "       bake_error_bench curve SCENE TPU COUNT POINT_SEED BOUNCES REF.txt "
               "SAMPLES,... off,on REPEAT [SKY] [SEED]\n"
               "       bake_error_bench compare A.txt B.txt\n");
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) return usage();
  const std::string mode = argv[1];
  try {
    if (mode == "compare" && argc == 4) {
      const PointError e = rmse(readValues(argv[2]), readValues(argv[3]));
      std::printf("{\"points\": %zu, \"rmse\": %.6g, \"mean\": %.6g, \"relativeRmse\": %.6g}\n",
                  e.points, e.rmse, e.mean, e.relative);
      return 0;
    }
    if (argc < 4) return usage();
    const float tpu = std::strtof(argv[3], nullptr);
    const Setup s = prepare(argv[2], tpu);
    if (mode == "texels") {
      std::printf("{\"texelsPerUnit\": %g, \"texels\": %llu, \"pages\": %zu}\n", tpu,
                  static_cast<unsigned long long>(coveredTexels(s.atlas, s.scene)),
                  s.atlas.pages.size());
      return 0;
    }
    if (argc < 6) return usage();
    const std::vector<Point> points =
        fixedPoints(s, std::atoi(argv[4]), std::strtoull(argv[5], nullptr, 10));
    if (mode == "points" && argc == 7) {
      std::ofstream out(argv[6]);
      out << "# x y z nx ny nz triangle duplicate (world space, geometric normal; duplicate: the "
             "triangle coincides with another)\n";
      char buf[192];
      for (const Point& p : points) {
        std::snprintf(buf, sizeof buf, "%.9g %.9g %.9g %.7g %.7g %.7g %d %d\n", p.position.x,
                      p.position.y, p.position.z, p.normal.x, p.normal.y, p.normal.z, p.triangle,
                      p.duplicate ? 1 : 0);
        out << buf;
      }
      return 0;
    }
    if (argc < 7) return usage();
    BakeOptions bo;
    bo.bounces = std::atoi(argv[6]);
    if (mode == "reference" && argc >= 10) {
      bo.samples = std::atoi(argv[7]);
      bo.seed = std::strtoull(argv[8], nullptr, 10);
      if (argc > 10) bo.skyRadiance = glm::vec3(std::strtof(argv[10], nullptr));
      const auto start = Clock::now();
      BakeResult baked = bake(s.scene, s.atlas, bo);
      PostOptions po;
      po.denoise = false;
      cleanLightmaps(s.scene, s.atlas, baked, po);
      const double wall = since(start);
      const std::vector<Lookup> values = measure(baked, points);
      std::size_t valid = 0;
      for (const Lookup& l : values) valid += l.valid ? 1 : 0;
      char header[256];
      std::snprintf(header, sizeof header,
                    "reference: %llu texels, %d samples, seed %llu, %d bounces, denoise off, "
                    "%.1f s",
                    static_cast<unsigned long long>(baked.stats.texels), bo.samples,
                    static_cast<unsigned long long>(bo.seed), bo.bounces, wall);
      writeValues(argv[9], values, header);
      std::printf(
          "{\"texels\": %llu, \"samples\": %d, \"seed\": %llu, \"bounces\": %d, "
          "\"bakeSeconds\": %.3f, \"wallSeconds\": %.3f, \"points\": %zu, \"validPoints\": %zu}\n",
          static_cast<unsigned long long>(baked.stats.texels), bo.samples,
          static_cast<unsigned long long>(bo.seed), bo.bounces, baked.stats.seconds, wall,
          points.size(), valid);
      return 0;
    }
    if (mode == "curve" && argc >= 11) {
      const std::vector<Lookup> reference = readValues(argv[7]);
      const std::vector<int> sampleCounts = intList(argv[8]);
      std::vector<bool> denoise;
      {
        std::stringstream list(argv[9]);
        std::string item;
        while (std::getline(list, item, ',')) denoise.push_back(item == "on");
      }
      const int repeat = std::max(1, std::atoi(argv[10]));
      if (argc > 11) bo.skyRadiance = glm::vec3(std::strtof(argv[11], nullptr));
      bo.seed = argc > 12 ? std::strtoull(argv[12], nullptr, 10) : 1;
      // One bake per sample count (and repeat); each denoise setting cleans its own copy, so
      // "denoise on" costs that bake plus its own clean-up, on exactly the same raw texels.
      for (int samples : sampleCounts) {
        bo.samples = samples;
        double bestBake = 1e300, bestIntegrate = 0, bestCpu = 0;
        std::vector<double> bakes;
        std::vector<double> bestPost(denoise.size(), 1e300);
        std::vector<PointError> errors(denoise.size());
        BakeStats stats;
        for (int r = 0; r < repeat; ++r) {
          const double cpu0 = cpuSeconds();
          const BakeResult baked = bake(s.scene, s.atlas, bo);
          const double cpu = cpuSeconds() - cpu0;
          bakes.push_back(baked.stats.seconds);
          if (baked.stats.seconds < bestBake) {
            bestCpu = cpu;
            bestBake = baked.stats.seconds;
            bestIntegrate = baked.stats.integrateSeconds;
          }
          stats = baked.stats;
          for (std::size_t d = 0; d < denoise.size(); ++d) {
            BakeResult cleaned = baked;
            PostOptions po;
            po.denoise = denoise[d];
            const auto postStart = Clock::now();
            cleanLightmaps(s.scene, s.atlas, cleaned, po);
            bestPost[d] = std::min(bestPost[d], since(postStart));
            if (r == 0) errors[d] = rmse(measure(cleaned, points), reference);
          }
        }
        std::string all;
        for (double b : bakes) all += (all.empty() ? "" : ", ") + std::to_string(b);
        for (std::size_t d = 0; d < denoise.size(); ++d) {
          const PointError& e = errors[d];
          std::printf(
              "{\"denoise\": %s, \"samples\": %d, \"texels\": %llu, \"bakeSeconds\": %.4f, "
              "\"bakeSecondsAll\": [%s], \"bakeCpuSeconds\": %.4f, \"integrateSeconds\": %.4f, "
              "\"postSeconds\": %.4f, "
              "\"seconds\": %.4f, \"rays\": %llu, \"points\": %zu, \"rmse\": %.6g, "
              "\"referenceMean\": %.6g, \"relativeRmse\": %.6g, \"peakRssKiB\": %ld}\n",
              denoise[d] ? "true" : "false", samples, static_cast<unsigned long long>(stats.texels),
              bestBake, all.c_str(), bestCpu, bestIntegrate, bestPost[d], bestBake + bestPost[d],
              static_cast<unsigned long long>(stats.shadowRays + stats.pathRays), e.points, e.rmse,
              e.mean, e.relative, peakRssKiB());
        }
        std::fflush(stdout);
      }
      return 0;
    }
    return usage();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 1;
  }
}
