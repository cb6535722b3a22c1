#include "bake/surface.h"

#include <algorithm>

#include <tbb/parallel_for.h>

#include "bake/sampling.h"

namespace lightbake {

namespace {
// A vertex normal within this of the face normal (1 - cosine; 0.08 degrees) is the face normal:
// the triangle is flat and a hit need not interpolate.
constexpr float kFlatNormalTolerance = 1e-6f;
}  // namespace

std::vector<TriangleRecord> triangleRecords(const Scene& scene) {
  std::vector<TriangleRecord> out(scene.triangles.size());
  tbb::parallel_for(std::size_t(0), scene.triangles.size(), [&](std::size_t t) {
    const glm::uvec3 v = scene.triangles[t];
    const glm::vec3 n = glm::cross(scene.positions[v.y] - scene.positions[v.x],
                                   scene.positions[v.z] - scene.positions[v.x]);
    TriangleRecord& r = out[t];
    if (glm::length(n) > 0) r.faceNormal = glm::normalize(n);
    for (int c = 0; c < 3; ++c) {
      const glm::vec3 vn =
          glm::length(scene.normals[v[c]]) > 0 ? scene.normals[v[c]] : r.faceNormal;
      const auto e = encodeOctahedral(vn);
      r.vertexNormals[c][0] = e[0];
      r.vertexNormals[c][1] = e[1];
      if (!(glm::dot(vn, r.faceNormal) > 1.0f - kFlatNormalTolerance)) r.flat = false;
    }
    const Material& m = scene.materials[scene.triangleMaterial[t]];
    r.albedo = glm::clamp(glm::vec3(m.baseColorFactor), glm::vec3(0.0f), glm::vec3(1.0f));
    r.emission = m.emission();
    r.doubleSided = m.doubleSided;
    r.albedoTextured = m.baseColorTexture.image >= 0;
    r.emissionTextured = m.emissiveTexture.image >= 0;
    r.bounces = scene.instances[scene.triangleInstance[t]].contributeGI;
  });
  return out;
}

}  // namespace lightbake
