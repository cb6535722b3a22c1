// How much the indirect-light denoiser brings a low-sample bake towards a high-sample one: the
// RMSE of indirect light and of the total, raw and denoised, against a reference bake of the
// same atlas with more samples (its own noise is in the figures: at 16x the samples it adds
// about a quarter of the raw error, in quadrature).
//
// usage: denoise_bench [SCENE] [texels-per-unit] [samples] [reference-samples] [bounces]
//                      [iterations,...] [sky-radiance]
// Defaults: ../shared/scenes/cornell_box/CornellBox-Original.obj 32 16 256 3, the filter's
// default iterations (a comma-separated list compares several on the same bakes) and no sky
// (give one for scenes without lights). For tuning, the environment variables
// DENOISE_LUMINANCE_SIGMA, DENOISE_CREASE_COSINE, DENOISE_NORMAL_POWER, DENOISE_PLANE_SIGMA,
// DENOISE_SLOPE_RIDGE and DENOISE_LINEAR_FIT (0 or 1) replace those settings; DENOISE_PNG=DIR
// writes page 0's indirect light (reference, raw, denoised per iteration count) as PNGs there.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>
#include <vector>

#include <lightbake/lightbake.h>

#include "post/denoise_filter.h"

using namespace lightbake;

namespace {

struct Errors {
  double indirect = 0.0, total = 0.0, meanIndirect = 0.0, meanTotal = 0.0;
};

// Over texels covered and not inside geometry (as cleanLightmaps judges them).
Errors rmse(const BakeResult& a, const BakeResult& reference) {
  Errors e;
  std::size_t n = 0;
  for (std::size_t p = 0; p < a.pages.size(); ++p) {
    const LightmapPage& page = a.pages[p];
    const LightmapPage& ref = reference.pages[p];
    for (std::size_t i = 0; i < page.covered.size(); ++i) {
      if (!page.covered[i] || page.backfaceFraction[i] > 0.1f) continue;
      const glm::vec3 di = page.sampledOverPi[i] - ref.sampledOverPi[i];
      const glm::vec3 dt = page.irradianceOverPi[i] - ref.irradianceOverPi[i];
      e.indirect += glm::dot(di, di) / 3.0;
      e.total += glm::dot(dt, dt) / 3.0;
      e.meanIndirect +=
          (ref.sampledOverPi[i].r + ref.sampledOverPi[i].g + ref.sampledOverPi[i].b) / 3.0;
      e.meanTotal +=
          (ref.irradianceOverPi[i].r + ref.irradianceOverPi[i].g + ref.irradianceOverPi[i].b) / 3.0;
      ++n;
    }
  }
  const double count = static_cast<double>(n ? n : 1);
  e.indirect = std::sqrt(e.indirect / count);
  e.total = std::sqrt(e.total / count);
  e.meanIndirect /= count;
  e.meanTotal /= count;
  return e;
}

// The page views cleanLightmaps builds, for running the filter alone with chosen settings.
std::vector<post::PageView> viewsOf(const Atlas& atlas, BakeResult& baked) {
  std::uint64_t invalid = 0;
  return post::pageViews(atlas, baked, PostOptions{}.backfaceTolerance, invalid);
}

post::DenoiseSettings settingsFromEnvironment() {
  post::DenoiseSettings s;
  auto read = [](const char* name, float& value) {
    if (const char* text = std::getenv(name)) value = std::strtof(text, nullptr);
  };
  read("DENOISE_LUMINANCE_SIGMA", s.luminanceSigma);
  read("DENOISE_CREASE_COSINE", s.creaseCosine);
  read("DENOISE_NORMAL_POWER", s.normalPower);
  read("DENOISE_PLANE_SIGMA", s.planeSigma);
  read("DENOISE_SLOPE_RIDGE", s.slopeRidge);
  float linear = s.linearFit ? 1.0f : 0.0f;
  read("DENOISE_LINEAR_FIT", linear);
  s.linearFit = linear != 0.0f;
  return s;
}

// Page 0's indirect light as a PNG in $DENOISE_PNG, when set, at a common scale.
void writeIndirectPng(const BakeResult& baked, float scale, const std::string& name) {
  const char* dir = std::getenv("DENOISE_PNG");
  if (!dir || baked.pages.empty()) return;
  const LightmapPage& page = baked.pages[0];
  const std::vector<std::uint8_t> png =
      encodeLightmapPng(page.width, page.height, page.sampledOverPi, scale);
  std::ofstream(std::string(dir) + "/" + name + ".png", std::ios::binary)
      .write(reinterpret_cast<const char*>(png.data()), static_cast<std::streamsize>(png.size()));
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
    const int referenceSamples = argc > 4 ? std::atoi(argv[4]) : 256;
    bo.bounces = argc > 5 ? std::atoi(argv[5]) : 3;
    std::vector<int> iterations;
    for (const char* list = argc > 6 ? argv[6] : ""; *list;) {
      char* end = nullptr;
      iterations.push_back(static_cast<int>(std::strtol(list, &end, 10)));
      list = *end == ',' ? end + 1 : end;
      if (end == list && *list) break;  // not a number: stop
    }
    bo.skyRadiance = glm::vec3(argc > 7 ? std::strtof(argv[7], nullptr) : 0.0f);
    if (iterations.empty()) iterations.push_back(post::DenoiseSettings{}.iterations);

    bo.seed = 1;
    const BakeResult noisy = bake(scene, atlas, bo);
    BakeOptions ro = bo;
    ro.samples = referenceSamples;
    ro.seed = 2;  // independent of the noisy bake
    const BakeResult reference = bake(scene, atlas, ro);
    std::printf("%s: %llu texels, %zu pages, %d bounces; bake %.1f s (%d spp), %.1f s (%d spp)\n",
                path, static_cast<unsigned long long>(noisy.stats.texels), atlas.pages.size(),
                bo.bounces, noisy.stats.seconds, bo.samples, reference.stats.seconds,
                referenceSamples);
    const Errors raw = rmse(noisy, reference);
    // Half the reference's brightest indirect texel is white: the darker walls stay visible.
    const float pngScale = 0.5f * lightmapScale({&reference.pages[0].sampledOverPi});
    writeIndirectPng(reference, pngScale, "reference");
    writeIndirectPng(noisy, pngScale, "raw");
    std::printf("reference means: indirect %.5f, total %.5f\n", raw.meanIndirect, raw.meanTotal);
    std::printf("raw %d spp:            indirect RMSE %.5f, total RMSE %.5f\n", bo.samples,
                raw.indirect, raw.total);
    for (int n : iterations) {
      BakeResult denoised = noisy;
      std::vector<post::PageView> views = viewsOf(atlas, denoised);
      post::DenoiseSettings settings = settingsFromEnvironment();
      settings.iterations = n;
      const auto start = std::chrono::steady_clock::now();
      post::denoiseIndirect(views, atlas, settings);
      const double seconds =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      const Errors e = rmse(denoised, reference);
      std::size_t nonFinite = 0;
      for (const LightmapPage& page : denoised.pages)
        for (const glm::vec3& v : page.irradianceOverPi)
          nonFinite += std::isfinite(v.r + v.g + v.b) ? 0 : 1;
      if (nonFinite) std::printf("  %zu texels not finite!\n", nonFinite);
      writeIndirectPng(denoised, pngScale, "denoised" + std::to_string(n));
      std::printf(
          "denoised, %d iterations: indirect RMSE %.5f (%.2fx lower), total RMSE %.5f (%.2fx "
          "lower); filter %.3f s\n",
          n, e.indirect, raw.indirect / e.indirect, e.total, raw.total / e.total, seconds);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 1;
  }
  return 0;
}
