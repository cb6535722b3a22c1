// Rays per second of the whole bake against a bare Embree loop in the same process, tracing the
// same rays: the bake runs once for its time, once more (same seed, so the same rays) recording
// every ray, and a plain TBB loop of rtcOccluded1 / rtcIntersect1 calls replays them. The
// issue's target: the bake keeps at least 80% of the bare rate.
//
// usage: bake_rays_bench SCENE [texels-per-unit] [samples] [bounces] [threads]
//
// threads (default all cores) limits the bake and the bare loop alike; one thread gives steadier
// figures on a machine that others share.
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>

#include <embree3/rtcore.h>
#include <pmmintrin.h>
#include <tbb/global_control.h>
#include <tbb/parallel_for.h>
#include <xmmintrin.h>

#include <lightbake/lightbake.h>

using namespace lightbake;

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s SCENE [texels-per-unit] [samples] [bounces] [threads]\n",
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
    std::unique_ptr<tbb::global_control> threadLimit;
    if (bo.threads > 0)
      threadLimit = std::make_unique<tbb::global_control>(
          tbb::global_control::max_allowed_parallelism, static_cast<std::size_t>(bo.threads));
    const BakeResult baked = bake(scene, atlas, bo);
    const std::uint64_t shadow = baked.stats.shadowRays, path = baked.stats.pathRays;
    const double bakeRate = static_cast<double>(shadow + path) / baked.stats.integrateSeconds;

    // The bare loop: its own Embree device and scene, no lightbake code on the ray path.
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
    BakeOptions recordOptions = bo;
    recordOptions.recordRays = &rays;
    bake(scene, atlas, recordOptions);
    const std::uint64_t total = rays.size();
    std::atomic<std::uint64_t> hits{0};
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
          rtcOccluded1(rtScene, &context, &rh.ray);
          local += rh.ray.tfar < 0;
        } else {
          rtcIntersect1(rtScene, &context, &rh);
          local += rh.hit.geomID != RTC_INVALID_GEOMETRY_ID;
        }
      }
      hits += local;
    });
    const double bareSeconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    const double bareRate = static_cast<double>(total) / bareSeconds;
    std::printf("scene %s, %llu texels, %d samples, %d bounces\n", argv[1],
                static_cast<unsigned long long>(baked.stats.texels), bo.samples, bo.bounces);
    std::printf("bake: %llu rays (%llu shadow, %llu path) in %.3f s of integration: %.3g rays/s\n",
                static_cast<unsigned long long>(total), static_cast<unsigned long long>(shadow),
                static_cast<unsigned long long>(path), baked.stats.integrateSeconds, bakeRate);
    if (total != shadow + path)
      std::printf("warning: recorded %llu rays, the bake counted %llu\n",
                  static_cast<unsigned long long>(total),
                  static_cast<unsigned long long>(shadow + path));
    std::printf("bare Embree loop: the same rays replayed in %.3f s: %.3g rays/s (%llu hits)\n",
                bareSeconds, bareRate, static_cast<unsigned long long>(hits.load()));
    std::printf("bake / bare: %.2f\n", bakeRate / bareRate);
    rtcReleaseScene(rtScene);
    rtcReleaseDevice(device);
  } catch (const Error& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 1;
  }
  return 0;
}
