#include "bake/emitters.h"

#include <algorithm>

#include "core/math.h"

namespace lightbake {

namespace {
// A double-sided emitter sends its radiance from both faces: twice the power of one side.
constexpr double kSidesOfDoubleSided = 2.0;
}  // namespace

Emitters::Emitters(const Scene& scene, const RayTracer& tracer,
                   std::vector<TriangleRecord>& records) {
  std::vector<double> power, areas;
  for (std::size_t t = 0; t < scene.triangles.size(); ++t) {
    // A back side (splitDoubleSided) emits through its double-sided original.
    if (scene.triangleDegenerate[t] || scene.instances[scene.triangleInstance[t]].backOf >= 0)
      continue;
    // No ray of the bake sees an instance without shadows (the tracer leaves it out): it gives
    // no light either.
    if (!scene.instances[scene.triangleInstance[t]].castShadows) continue;
    const Material& m = scene.materials[scene.triangleMaterial[t]];
    const glm::vec3 e = m.emission();
    const double brightness = luminance(glm::dvec3(e));
    if (!(brightness > 0)) continue;
    const glm::uvec3 v = scene.triangles[t];
    Emitter emitter;
    emitter.corner = scene.positions[v.x];
    emitter.edge1 = scene.positions[v.y] - scene.positions[v.x];
    emitter.edge2 = scene.positions[v.z] - scene.positions[v.x];
    emitter.normal = records[t].faceNormal;
    emitter.emission = e;
    for (int c = 0; c < 3; ++c)
      emitter.offset = std::max(emitter.offset, tracer.originOffset(scene.positions[v[c]]));
    emitter.triangle = static_cast<std::uint32_t>(t);
    emitter.doubleSided = m.doubleSided;
    emitter.textured = m.emissiveTexture.image >= 0;
    const double area =
        0.5 * glm::length(glm::cross(glm::dvec3(emitter.edge1), glm::dvec3(emitter.edge2)));
    areas.push_back(area);
    emitters_.push_back(emitter);
    power.push_back(brightness * area * (m.doubleSided ? kSidesOfDoubleSided : 1.0));
  }
  double total = 0.0;
  for (double p : power) total += p;
  for (std::size_t i = 0; i < emitters_.size(); ++i) {
    emitters_[i].pdfArea = static_cast<float>(power[i] / total) / static_cast<float>(areas[i]);
    records[emitters_[i].triangle].emitterPdfArea = emitters_[i].pdfArea;
  }
  table_ = AliasTable(power);
}

}  // namespace lightbake
