#include "trace/ray_tracer.h"

#include "core/texture.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <vector>

#include <embree3/rtcore.h>
#include <pmmintrin.h>
#include <tbb/enumerable_thread_specific.h>
#include <xmmintrin.h>

#include <fmt/format.h>

#include <lightbake/error.h>

namespace lightbake {

struct RayTracer::Impl {
  RTCDevice device = nullptr;
  RTCScene scene = nullptr;
  std::vector<std::int32_t> sceneTriangle;  // Embree primitive ID -> Scene triangle
  const Scene* source = nullptr;
  std::vector<std::uint8_t> masked;  // per primitive: alphaMode MASK
  bool recording = false;
  tbb::enumerable_thread_specific<std::vector<RecordedRay>> recorded;
};

namespace {

// alphaMode MASK: a hit where the base colour's alpha (factor x texture at TEXCOORD_0) is below
// the cutoff is no hit, for shadows and paths alike.
void alphaMaskFilter(const RTCFilterFunctionNArguments* args) {
  const auto* impl = static_cast<const RayTracer::Impl*>(args->geometryUserPtr);
  for (unsigned i = 0; i < args->N; ++i) {
    if (args->valid[i] != -1) continue;
    const unsigned prim = RTCHitN_primID(args->hit, args->N, i);
    if (!impl->masked[prim]) continue;
    const Scene& scene = *impl->source;
    const auto t = static_cast<std::size_t>(impl->sceneTriangle[prim]);
    const Material& m = scene.materials[scene.triangleMaterial[t]];
    float alpha = m.baseColorFactor.a;
    if (m.baseColorTexture.image >= 0) {
      const float u = RTCHitN_u(args->hit, args->N, i), v = RTCHitN_v(args->hit, args->N, i);
      const glm::uvec3 c = scene.triangles[t];
      const glm::vec2 uv = scene.texcoords0[c.x] * (1.0f - u - v) + scene.texcoords0[c.y] * u +
                           scene.texcoords0[c.z] * v;
      alpha *= sampleSrgbTexture(scene.images[static_cast<std::size_t>(m.baseColorTexture.image)],
                                 m.baseColorTexture, uv)
                   .a;
    }
    if (alpha < m.alphaCutoff) args->valid[i] = 0;
  }
}

}  // namespace

TracingFloatMode::TracingFloatMode() : savedControl_(_mm_getcsr()) {
  _MM_SET_FLUSH_ZERO_MODE(_MM_FLUSH_ZERO_ON);
  _MM_SET_DENORMALS_ZERO_MODE(_MM_DENORMALS_ZERO_ON);
}

TracingFloatMode::~TracingFloatMode() {
  _mm_setcsr(savedControl_);
}

RayTracer::RayTracer(const Scene& scene, bool bake) : impl_(std::make_unique<Impl>()) {
  impl_->device = rtcNewDevice(nullptr);
  if (!impl_->device)
    throw Error(fmt::format("Embree: cannot create a device (error {})",
                            static_cast<int>(rtcGetDeviceError(nullptr))));
  impl_->scene = rtcNewScene(impl_->device);
  rtcSetSceneFlags(impl_->scene, RTC_SCENE_FLAG_ROBUST);
  rtcSetSceneBuildQuality(impl_->scene, RTC_BUILD_QUALITY_HIGH);

  // What rays see: not degenerate; for the bake not of an instance that casts no shadow; never
  // a back side that splitDoubleSided made (its double-sided original stands for both sides,
  // and a coincident copy would only tie with it).
  std::vector<std::uint8_t> seen(scene.triangles.size(), 0);
  std::size_t count = 0;
  for (std::size_t t = 0; t < scene.triangles.size(); ++t) {
    const PrimitiveInstance& inst = scene.instances[scene.triangleInstance[t]];
    seen[t] = !scene.triangleDegenerate[t] && inst.backOf < 0 && (!bake || inst.castShadows);
    count += seen[t];
  }
  if (count == 0 || scene.positions.empty()) {  // nothing to hit
    rtcCommitScene(impl_->scene);
    return;
  }
  RTCGeometry geometry = rtcNewGeometry(impl_->device, RTC_GEOMETRY_TYPE_TRIANGLE);
  auto* vertices = static_cast<float*>(rtcSetNewGeometryBuffer(geometry, RTC_BUFFER_TYPE_VERTEX, 0,
                                                               RTC_FORMAT_FLOAT3, 3 * sizeof(float),
                                                               scene.positions.size()));
  for (std::size_t v = 0; v < scene.positions.size(); ++v)
    for (int k = 0; k < 3; ++k) vertices[3 * v + k] = scene.positions[v][k];
  auto* indices = static_cast<unsigned*>(rtcSetNewGeometryBuffer(
      geometry, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(unsigned), count));
  std::size_t k = 0;
  glm::vec3 lo(std::numeric_limits<float>::max()), hi(-std::numeric_limits<float>::max());
  for (std::size_t t = 0; t < scene.triangles.size(); ++t) {
    if (!seen[t]) continue;
    for (int c = 0; c < 3; ++c) {
      indices[3 * k + c] = scene.triangles[t][c];
      lo = glm::min(lo, scene.positions[scene.triangles[t][c]]);
      hi = glm::max(hi, scene.positions[scene.triangles[t][c]]);
    }
    impl_->sceneTriangle.push_back(static_cast<std::int32_t>(t));
    impl_->masked.push_back(
        scene.materials[scene.triangleMaterial[t]].alphaMode == AlphaMode::Mask ? 1 : 0);
    ++k;
  }
  impl_->source = &scene;
  if (std::find(impl_->masked.begin(), impl_->masked.end(), 1) != impl_->masked.end()) {
    rtcSetGeometryUserData(geometry, impl_.get());
    rtcSetGeometryIntersectFilterFunction(geometry, &alphaMaskFilter);
    rtcSetGeometryOccludedFilterFunction(geometry, &alphaMaskFilter);
  }
  rtcCommitGeometry(geometry);
  rtcAttachGeometry(impl_->scene, geometry);
  rtcReleaseGeometry(geometry);
  rtcCommitScene(impl_->scene);
  minimumOffset_ = kMinimumOffsetPerDiagonal * std::max(kMinimumDiagonal, glm::length(hi - lo));
}

RayTracer::~RayTracer() {
  if (impl_->scene) rtcReleaseScene(impl_->scene);
  if (impl_->device) rtcReleaseDevice(impl_->device);
}

namespace {

// Writes the ray's fields in place. Building an RTCRay by value and copying it would make the
// compiler reload 16-byte halves of just-written 4-byte stores, a store-forwarding stall on every
// ray.
void setRay(RTCRay& ray, const glm::vec3& o, const glm::vec3& d, float tNear, float tFar) {
  ray.org_x = o.x;
  ray.org_y = o.y;
  ray.org_z = o.z;
  ray.tnear = tNear;
  ray.dir_x = d.x;
  ray.dir_y = d.y;
  ray.dir_z = d.z;
  ray.time = 0.0f;
  ray.tfar = tFar;
  ray.mask = RayTracer::kEveryGeometryMask;
  ray.id = 0;
  ray.flags = 0;
}

}  // namespace

void RayTracer::startRecording() {
  impl_->recording = true;
}

std::vector<RecordedRay> RayTracer::takeRecorded() {
  std::vector<RecordedRay> all;
  for (auto& local : impl_->recorded) all.insert(all.end(), local.begin(), local.end());
  impl_->recorded.clear();
  impl_->recording = false;
  return all;
}

bool RayTracer::occluded(const glm::vec3& origin, const glm::vec3& direction, float tNear,
                         float tFar) const {
  if (impl_->recording) impl_->recorded.local().push_back({origin, direction, tFar, true});
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  RTCRay ray;
  setRay(ray, origin, direction, tNear, tFar);
  rtcOccluded1(impl_->scene, &context, &ray);
  return ray.tfar < 0.0f;  // Embree sets tfar to -inf on a hit
}

RayTracer::Hit RayTracer::intersect(const glm::vec3& origin, const glm::vec3& direction,
                                    float tNear, float tFar) const {
  if (impl_->recording) impl_->recorded.local().push_back({origin, direction, tFar, false});
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  RTCRayHit rayHit;
  setRay(rayHit.ray, origin, direction, tNear, tFar);
  rayHit.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rayHit.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
  rtcIntersect1(impl_->scene, &context, &rayHit);
  Hit hit;
  if (rayHit.hit.geomID == RTC_INVALID_GEOMETRY_ID) return hit;
  hit.triangle = impl_->sceneTriangle[rayHit.hit.primID];
  hit.distance = rayHit.ray.tfar;
  hit.barycentric = glm::vec2(rayHit.hit.u, rayHit.hit.v);
  return hit;
}

namespace {

const RayTracer::Ray& rayAt(const RayTracer::Ray* rays, std::size_t k, std::size_t stride) {
  return *reinterpret_cast<const RayTracer::Ray*>(reinterpret_cast<const char*>(rays) + k * stride);
}

}  // namespace

void RayTracer::record(const Ray* rays, std::size_t n, std::size_t stride, bool occlusion) const {
  if (!impl_->recording) return;
  std::vector<RecordedRay>& out = impl_->recorded.local();
  for (std::size_t k = 0; k < n; ++k) {
    const Ray& r = rayAt(rays, k, stride);
    out.push_back({r.origin, r.direction, r.tFar, occlusion});
  }
}

// The batch records go to Embree as they are: their layout must be Embree's.
static_assert(sizeof(RayTracer::Ray) == sizeof(RTCRay) && alignof(RayTracer::Ray) >= 16 &&
              offsetof(RayTracer::Ray, direction) == offsetof(RTCRay, dir_x) &&
              offsetof(RayTracer::Ray, tFar) == offsetof(RTCRay, tfar) &&
              offsetof(RayTracer::Ray, flags) == offsetof(RTCRay, flags));
static_assert(sizeof(RayTracer::RayHit) == sizeof(RTCRayHit) && RTC_MAX_INSTANCE_LEVEL_COUNT == 1 &&
              offsetof(RayTracer::RayHit, u) == offsetof(RTCRayHit, hit.u) &&
              offsetof(RayTracer::RayHit, triangle) == offsetof(RTCRayHit, hit.primID) &&
              offsetof(RayTracer::RayHit, geometry) == offsetof(RTCRayHit, hit.geomID) &&
              offsetof(RayTracer::RayHit, instance) == offsetof(RTCRayHit, hit.instID));

void RayTracer::occluded(Ray* rays, std::size_t n, std::size_t stride) const {
  record(rays, n, stride, true);
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  RTCScene scene = impl_->scene;
  auto* bytes = reinterpret_cast<char*>(rays);
  for (std::size_t k = 0; k < n; ++k)
    rtcOccluded1(scene, &context, reinterpret_cast<RTCRay*>(bytes + k * stride));
}

void RayTracer::intersect(RayHit* rays, std::size_t n, std::size_t stride) const {
  record(&rays->ray, n, stride, false);
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  RTCScene scene = impl_->scene;
  const std::int32_t* sceneTriangle = impl_->sceneTriangle.data();
  auto* bytes = reinterpret_cast<char*>(rays);
  for (std::size_t k = 0; k < n; ++k) {
    auto* r = reinterpret_cast<RayHit*>(bytes + k * stride);
    rtcIntersect1(scene, &context, reinterpret_cast<RTCRayHit*>(r));
    r->triangle = r->geometry == RTC_INVALID_GEOMETRY_ID
                      ? -1
                      : sceneTriangle[static_cast<std::uint32_t>(r->triangle)];
  }
}

}  // namespace lightbake
