// Rays per second of the whole bake against a bare Embree loop in the same process, tracing the
// same rays: the bake runs once recording every ray, then, for each of `rounds` rounds, once for
// its time (same seed, so the same rays) and a plain TBB loop of rtcOccluded1 / rtcIntersect1
// calls replays the recorded rays. The target: the bake keeps at least 80% of the bare rate.
//
// usage: bake_rays_bench SCENE [texels-per-unit] [samples] [bounces] [threads] [rounds]
//
// threads (default all cores) limits the bake and the bare loop alike; one thread gives steadier
// figures on a machine that others share. Rounds (default 5) alternate the two, so that a slow
// spell of a shared machine (where a run's time may swing by 10%) falls on both alike. The figures
// are each one's fastest round, the time least disturbed, and the median of the rounds' ratios.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <vector>

#include <embree3/rtcore.h>
#include <pmmintrin.h>
#include <tbb/global_control.h>
#include <tbb/parallel_for.h>
#include <xmmintrin.h>

#include <lightbake/lightbake.h>

#include "bake/bake_bench.h"

using namespace lightbake;

namespace {

// The bare loop: rays replayed by rtcOccluded1 / rtcIntersect1 in a TBB loop, no lightbake code
// on the ray path. Returns its seconds; `hits` counts the rays that hit something.
double replay(RTCScene scene, const std::vector<RecordedRay>& rays, std::uint64_t& hits) {
  const std::uint64_t total = rays.size();
  std::atomic<std::uint64_t> hitCount{0};
  const auto start = std::chrono::steady_clock::now();
  tbb::parallel_for(std::uint64_t(0), total, std::uint64_t(4096), [&](std::uint64_t r0) {
    _MM_SET_FLUSH_ZERO_MODE(_MM_FLUSH_ZERO_ON);
    _MM_SET_DENORMALS_ZERO_MODE(_MM_DENORMALS_ZERO_ON);
    std::uint64_t local = 0;
    const std::uint64_t r1 = std::min(total, r0 + 4096);
    for (std::uint64_t r = r0; r < r1; ++r) {
      const RecordedRay& ray = rays[static_cast<std::size_t>(r)];
      RTCIntersectContext context;
      rtcInitIntersectContext(&context);
      RTCRayHit rh{};
      rh.ray.org_x = ray.origin.x, rh.ray.org_y = ray.origin.y, rh.ray.org_z = ray.origin.z;
      rh.ray.dir_x = ray.direction.x, rh.ray.dir_y = ray.direction.y;
      rh.ray.dir_z = ray.direction.z;
      rh.ray.tnear = 0.0f;
      rh.ray.tfar = ray.tFar;
      rh.ray.mask = 0xFFFFFFFFu;
      rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
      if (ray.occlusion) {
        rtcOccluded1(scene, &context, &rh.ray);
        local += rh.ray.tfar < 0;
      } else {
        rtcIntersect1(scene, &context, &rh);
        local += rh.hit.geomID != RTC_INVALID_GEOMETRY_ID;
      }
    }
    hitCount += local;
  });
  hits = hitCount.load();
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr,
                 "usage: %s SCENE [texels-per-unit] [samples] [bounces] [threads] [rounds]\n",
                 argv[0]);
    return 2;
  }
  try {
    const Scene scene = loadScene(argv[1]);
    UnwrapOptions uo;
    uo.texelsPerUnit = argc > 2 ? std::strtof(argv[2], nullptr) : 16.0f;
    const Atlas atlas = pack(scene, unwrap(scene, uo), PackOptions{});
    BakeOptions bo;
    bo.samples = argc > 3 ? std::atoi(argv[3]) : 16;
    bo.bounces = argc > 4 ? std::atoi(argv[4]) : 3;
    bo.skyRadiance = glm::vec3(1.0f);
    bo.threads = argc > 5 ? std::atoi(argv[5]) : 0;
    const int rounds = argc > 6 ? std::max(1, std::atoi(argv[6])) : 5;
    std::unique_ptr<tbb::global_control> threadLimit;
    if (bo.threads > 0)
      threadLimit = std::make_unique<tbb::global_control>(
          tbb::global_control::max_allowed_parallelism, static_cast<std::size_t>(bo.threads));

    // The bare loop's own Embree device and scene, built as RayTracer builds its own.
    RTCDevice device = rtcNewDevice(nullptr);
    RTCScene rtScene = rtcNewScene(device);
    rtcSetSceneFlags(rtScene, RTC_SCENE_FLAG_ROBUST);
    rtcSetSceneBuildQuality(rtScene, RTC_BUILD_QUALITY_HIGH);
    RTCGeometry geometry = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_TRIANGLE);
    auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(
        geometry, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 12, scene.positions.size()));
    for (std::size_t i = 0; i < scene.positions.size(); ++i)
      for (int k = 0; k < 3; ++k) v[3 * i + k] = scene.positions[i][k];
    std::size_t count = 0;
    for (std::uint8_t d : scene.triangleDegenerate) count += d ? 0 : 1;
    auto* idx = static_cast<unsigned*>(
        rtcSetNewGeometryBuffer(geometry, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 12, count));
    for (std::size_t t = 0, k = 0; t < scene.triangles.size(); ++t)
      if (!scene.triangleDegenerate[t]) {
        for (int c = 0; c < 3; ++c) idx[3 * k + c] = scene.triangles[t][c];
        ++k;
      }
    rtcCommitGeometry(geometry);
    rtcAttachGeometry(rtScene, geometry);
    rtcReleaseGeometry(geometry);
    rtcCommitScene(rtScene);

    std::vector<RecordedRay> rays;
    const BakeResult recorded = bakeRecordingRays(scene, atlas, bo, &rays);
    const std::uint64_t total = rays.size();
    const std::uint64_t shadow = recorded.stats.shadowRays, path = recorded.stats.pathRays;
    if (total != shadow + path)
      std::printf("warning: recorded %llu rays, the bake counted %llu\n",
                  static_cast<unsigned long long>(total),
                  static_cast<unsigned long long>(shadow + path));

    std::vector<double> bakeSeconds, bareSeconds, ratios;
    std::uint64_t hits = 0;
    for (int r = 0; r < rounds; ++r) {
      const BakeResult baked = bake(scene, atlas, bo);
      if (baked.stats.shadowRays != shadow || baked.stats.pathRays != path)
        std::printf("warning: round %d traced other rays than the recorded bake\n", r + 1);
      bakeSeconds.push_back(baked.stats.integrateSeconds);
      bareSeconds.push_back(replay(rtScene, rays, hits));
      ratios.push_back(bareSeconds.back() / bakeSeconds.back());
      std::printf("round %d: bake %.3f s, bare %.3f s, bake / bare %.3f\n", r + 1,
                  bakeSeconds.back(), bareSeconds.back(), ratios.back());
    }
    const double bakeBest = *std::min_element(bakeSeconds.begin(), bakeSeconds.end());
    const double bareBest = *std::min_element(bareSeconds.begin(), bareSeconds.end());
    const double bakeRate = static_cast<double>(total) / bakeBest;
    const double bareRate = static_cast<double>(total) / bareBest;
    std::printf("scene %s, %llu texels, %d samples, %d bounces, %d rounds\n", argv[1],
                static_cast<unsigned long long>(recorded.stats.texels), bo.samples, bo.bounces,
                rounds);
    std::printf("bake: %llu rays (%llu shadow, %llu path) in %.3f s of integration: %.3g rays/s\n",
                static_cast<unsigned long long>(total), static_cast<unsigned long long>(shadow),
                static_cast<unsigned long long>(path), bakeBest, bakeRate);
    std::printf("bare Embree loop: the same rays replayed in %.3f s: %.3g rays/s (%llu hits)\n",
                bareBest, bareRate, static_cast<unsigned long long>(hits));
    std::printf("bake / bare: %.2f (fastest rounds); median of the rounds' ratios %.2f\n",
                bakeRate / bareRate, median(ratios));
    rtcReleaseScene(rtScene);
    rtcReleaseDevice(device);
  } catch (const Error& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 1;
  }
  return 0;
}
