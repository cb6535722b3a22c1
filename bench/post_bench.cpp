// What cleanLightmaps (post.h) does to a real bake, in numbers: invalid texels with and without
// unocclude, texels refilled, charts left without a single valid texel, seam steps before and
// after stitching, and the RMSE of the total light against a reference bake with 16x the
// samples (another seed), with the denoiser off and on. The reference is cleaned with the
// denoiser off (invalid texels refilled, seams stitched, padding dilated), so both sides are
// compared as a renderer would read them.
//
// usage: post_bench SCENE [texels-per-unit] [samples] [bounces] [sky] [reference-factor]
// Defaults: ../shared/scenes/cornell_box/CornellBox-Original.obj 32 16 3 0 16.
// POST_BENCH_NO_REFERENCE=1 skips the reference bake (and the RMSE lines);
// POST_BENCH_NO_UNOCCLUDE_BAKE=1 skips the bake without unocclude; POST_BENCH_BLACK_CHARTS=N
// lists the N charts with the most texels left black after cleaning.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <vector>

#include <lightbake/lightbake.h>

using namespace lightbake;

namespace {

// Rec. 709 luminance, as src/core/math.h has it (this bench sees only the public headers).
double luminance(const glm::vec3& c) {
  return 0.2126 * c.r + 0.7152 * c.g + 0.0722 * c.b;
}

double seconds(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - since).count();
}

struct Errors {
  double total = 0.0, sampled = 0.0, mean = 0.0, meanSampled = 0.0;
  std::size_t texels = 0;
};

// RMSE (per channel) over texels covered and valid in both results.
Errors rmse(const BakeResult& a, const BakeResult& reference) {
  Errors e;
  for (std::size_t p = 0; p < a.pages.size(); ++p) {
    const LightmapPage& page = a.pages[p];
    const LightmapPage& ref = reference.pages[p];
    for (std::size_t i = 0; i < page.covered.size(); ++i) {
      if (!page.covered[i] || !page.valid[i] || !ref.valid[i]) continue;
      const glm::vec3 dt = page.irradianceOverPi[i] - ref.irradianceOverPi[i];
      const glm::vec3 ds = page.sampledOverPi[i] - ref.sampledOverPi[i];
      e.total += glm::dot(dt, dt) / 3.0;
      e.sampled += glm::dot(ds, ds) / 3.0;
      const glm::vec3& r = ref.irradianceOverPi[i];
      const glm::vec3& s = ref.sampledOverPi[i];
      e.mean += (r.r + r.g + r.b) / 3.0;
      e.meanSampled += (s.r + s.g + s.b) / 3.0;
      ++e.texels;
    }
  }
  const double n = static_cast<double>(e.texels ? e.texels : 1);
  e.total = std::sqrt(e.total / n);
  e.sampled = std::sqrt(e.sampled / n);
  e.mean /= n;
  e.meanSampled /= n;
  return e;
}

// Charts as the cleaned result sees them: texels, valid texels, and texels left black (all
// channels of E/pi exactly zero) after cleaning.
struct ChartFigures {
  std::size_t charts = 0, chartsWithoutValid = 0, texelsInThem = 0;
  std::size_t blackTexels = 0, blackTexelsInChartsWithoutValid = 0;
  // Texels whose shading normal points behind their face: the bake's paths all start below the
  // surface there, so they get no light.
  std::size_t flipped = 0, flippedBlack = 0;
  std::size_t largestWithoutValid = 0;
  std::int32_t largestWithoutValidChart = -1;
};

ChartFigures chartFigures(const Atlas& atlas, const BakeResult& r) {
  std::map<std::int32_t, std::pair<std::size_t, std::size_t>> count;  // chart: texels, valid
  for (std::size_t p = 0; p < r.pages.size(); ++p) {
    const TexelSamples& s = r.samples[p];
    for (std::size_t i = 0; i < s.triangle.size(); ++i) {
      if (s.triangle[i] < 0) continue;
      const std::int32_t c = atlas.charts.chartOfTriangle[static_cast<std::size_t>(s.triangle[i])];
      ++count[c].first;
      count[c].second += r.pages[p].valid[i];
    }
  }
  ChartFigures f;
  f.charts = count.size();
  for (const auto& [c, n] : count)
    if (n.second == 0) {
      ++f.chartsWithoutValid;
      f.texelsInThem += n.first;
      if (n.first > f.largestWithoutValid)
        f.largestWithoutValid = n.first, f.largestWithoutValidChart = c;
    }
  for (std::size_t p = 0; p < r.pages.size(); ++p) {
    const TexelSamples& s = r.samples[p];
    for (std::size_t i = 0; i < s.triangle.size(); ++i) {
      if (s.triangle[i] < 0) continue;
      const glm::vec3& v = r.pages[p].irradianceOverPi[i];
      const bool flipped = glm::dot(s.normal[i], s.geometricNormal[i]) <= 0.0f;
      f.flipped += flipped;
      if (v.r != 0.0f || v.g != 0.0f || v.b != 0.0f) continue;
      f.flippedBlack += flipped;
      ++f.blackTexels;
      const std::int32_t c = atlas.charts.chartOfTriangle[static_cast<std::size_t>(s.triangle[i])];
      if (count[c].second == 0) ++f.blackTexelsInChartsWithoutValid;
    }
  }
  return f;
}

// The charts behind black texels, largest first: texels, valid texels, black texels after
// cleaning, mean back-face fraction, mean baked luminance and where they are.
void listBlackCharts(const Atlas& atlas, const BakeResult& baked, const BakeResult& cleaned,
                     std::size_t limit) {
  struct Figures {
    std::size_t texels = 0, valid = 0, black = 0, flipped = 0;
    double backface = 0.0, baked = 0.0;
    glm::vec3 lo{1e30f}, hi{-1e30f}, normal{0.0f};
  };
  std::map<std::int32_t, Figures> charts;
  for (std::size_t p = 0; p < cleaned.pages.size(); ++p) {
    const TexelSamples& s = cleaned.samples[p];
    for (std::size_t i = 0; i < s.triangle.size(); ++i) {
      if (s.triangle[i] < 0) continue;
      const std::int32_t c = atlas.charts.chartOfTriangle[static_cast<std::size_t>(s.triangle[i])];
      Figures& f = charts[c];
      ++f.texels;
      f.valid += cleaned.pages[p].valid[i];
      const glm::vec3& v = cleaned.pages[p].irradianceOverPi[i];
      f.black += v.r == 0.0f && v.g == 0.0f && v.b == 0.0f;
      f.backface += baked.pages[p].backfaceFraction[i];
      f.baked += luminance(baked.pages[p].irradianceOverPi[i]);
      f.lo = glm::min(f.lo, s.position[i]);
      f.hi = glm::max(f.hi, s.position[i]);
      f.normal += s.geometricNormal[i];
      f.flipped += glm::dot(s.normal[i], s.geometricNormal[i]) < 0.0f;
    }
  }
  std::vector<std::pair<std::size_t, std::int32_t>> order;
  for (const auto& [c, f] : charts)
    if (f.black > 0) order.push_back({f.black, c});
  std::sort(order.rbegin(), order.rend());
  if (std::getenv("POST_BENCH_ALL_INVALID_CHARTS")) {
    // Then every chart without a single valid texel, whatever its colour.
    order.clear();
    for (const auto& [c, f] : charts)
      if (f.valid == 0) order.push_back({f.texels, c});
    std::sort(order.rbegin(), order.rend());
    limit = order.size();
  }
  for (std::size_t k = 0; k < std::min(limit, order.size()); ++k) {
    const std::int32_t c = order[k].second;
    const Figures& f = charts[c];
    const glm::vec3 n = f.normal / static_cast<float>(f.texels);
    std::printf(
        "  chart %d: %zu texels, %zu valid, %zu black, %zu with the shading normal behind the "
        "face; back faces %.2f, baked luminance "
        "%.4f; (%.1f %.1f %.1f)..(%.1f %.1f %.1f), normal (%.2f %.2f %.2f)\n",
        c, f.texels, f.valid, f.black, f.flipped, f.backface / f.texels, f.baked / f.texels, f.lo.x,
        f.lo.y, f.lo.z, f.hi.x, f.hi.y, f.hi.z, n.x, n.y, n.z);
  }
}

void printSeams(const char* what, const PostStats& s) {
  std::printf(
      "%s: %zu seam edges, step max %.2f%% mean %.3f%% before; max %.2f%% mean %.3f%% after\n",
      what, s.seamEdges, 100.0 * s.seamStepMaxBefore, 100.0 * s.seamStepMeanBefore,
      100.0 * s.seamStepMaxAfter, 100.0 * s.seamStepMeanAfter);
}

}  // namespace

int main(int argc, char** argv) {
  const char* path = argc > 1 ? argv[1] : "../shared/scenes/cornell_box/CornellBox-Original.obj";
  try {
    const Scene scene = loadScene(path);
    UnwrapOptions uo;
    uo.texelsPerUnit = argc > 2 ? std::strtof(argv[2], nullptr) : 32.0f;
    const Atlas atlas = pack(scene, unwrap(scene, uo), PackOptions{});
    BakeOptions bo;
    bo.samples = argc > 3 ? std::atoi(argv[3]) : 16;
    bo.bounces = argc > 4 ? std::atoi(argv[4]) : 3;
    bo.skyRadiance = glm::vec3(argc > 5 ? std::strtof(argv[5], nullptr) : 0.0f);
    const int factor = argc > 6 ? std::atoi(argv[6]) : 16;
    bo.seed = 1;
    const bool withReference = !std::getenv("POST_BENCH_NO_REFERENCE");
    const bool withKept = !std::getenv("POST_BENCH_NO_UNOCCLUDE_BAKE");

    const BakeResult noisy = bake(scene, atlas, bo);
    std::printf(
        "%s: %zu triangles, %zu charts, %zu pages, %llu texels; %d spp, %d bounces, sky %g; "
        "bake %.1f s\n",
        path, scene.triangles.size(), atlas.charts.charts.size(), atlas.pages.size(),
        static_cast<unsigned long long>(noisy.stats.texels), bo.samples, bo.bounces,
        bo.skyRadiance.r, noisy.stats.seconds);
    std::printf("unocclude moved %llu samples\n",
                static_cast<unsigned long long>(noisy.stats.unoccludedTexels));

    if (withKept) {
      BakeOptions ko = bo;
      ko.unocclude = false;
      BakeResult kept = bake(scene, atlas, ko);
      const PostStats s = cleanLightmaps(scene, atlas, kept);
      const ChartFigures f = chartFigures(atlas, kept);
      std::printf(
          "unocclude off: %llu invalid texels (%.2f%%), %llu refilled, %llu borrowed, %zu charts "
          "without a "
          "valid texel (%zu texels), %zu black texels\n",
          static_cast<unsigned long long>(s.invalidTexels),
          100.0 * s.invalidTexels / std::max<double>(1, kept.stats.texels),
          static_cast<unsigned long long>(s.refilledTexels),
          static_cast<unsigned long long>(s.borrowedTexels), f.chartsWithoutValid, f.texelsInThem,
          f.blackTexels);
    }

    // Post with every step, and without the denoiser, on copies of the same bake.
    BakeResult full = noisy;
    auto start = std::chrono::steady_clock::now();
    const PostStats s = cleanLightmaps(scene, atlas, full);
    const double postSeconds = seconds(start);
    const ChartFigures f = chartFigures(atlas, full);
    std::printf(
        "unocclude on:  %llu invalid texels (%.2f%%), %llu refilled, %zu charts without a "
        "valid texel (%zu texels; largest chart %d with %zu), %zu black texels (%zu in "
        "those charts); %llu borrowed from touching charts; %zu texels with the shading normal "
        "behind the face (%zu black); post %.2f s\n",
        static_cast<unsigned long long>(s.invalidTexels),
        100.0 * s.invalidTexels / std::max<double>(1, noisy.stats.texels),
        static_cast<unsigned long long>(s.refilledTexels), f.chartsWithoutValid, f.texelsInThem,
        f.largestWithoutValidChart, f.largestWithoutValid, f.blackTexels,
        f.blackTexelsInChartsWithoutValid, static_cast<unsigned long long>(s.borrowedTexels),
        f.flipped, f.flippedBlack, postSeconds);
    printSeams("seams (denoise on)", s);
    if (const char* list = std::getenv("POST_BENCH_BLACK_CHARTS"))
      listBlackCharts(atlas, noisy, full, static_cast<std::size_t>(std::atoi(list)));

    PostOptions off;
    off.denoise = false;
    BakeResult plain = noisy;
    const PostStats sp = cleanLightmaps(scene, atlas, plain, off);
    printSeams("seams (denoise off)", sp);

    if (!withReference) return 0;
    BakeOptions ro = bo;
    ro.samples = factor * bo.samples;
    ro.seed = 2;  // independent of the noisy bake
    BakeResult reference = bake(scene, atlas, ro);
    std::printf("reference: %d spp, bake %.1f s\n", ro.samples, reference.stats.seconds);
    const PostStats sr = cleanLightmaps(scene, atlas, reference, off);
    printSeams("seams (reference, denoise off)", sr);
    const Errors eOff = rmse(plain, reference), eOn = rmse(full, reference);
    std::printf("RMSE vs reference over %zu texels (mean E/pi %.5f, sampled part %.5f):\n",
                eOff.texels, eOff.mean, eOff.meanSampled);
    std::printf("  denoise off: total %.5f (%.2f%% of mean), sampled %.5f\n", eOff.total,
                100.0 * eOff.total / eOff.mean, eOff.sampled);
    std::printf("  denoise on:  total %.5f (%.2f%% of mean), sampled %.5f; %.2fx lower\n",
                eOn.total, 100.0 * eOn.total / eOn.mean, eOn.sampled, eOff.total / eOn.total);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 1;
  }
  return 0;
}
