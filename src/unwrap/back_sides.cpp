// Back sides for `--double-sided both` (unwrap.h, splitDoubleSided): a mirrored copy of each
// double-sided instance, appended so that every instance keeps contiguous ranges.
#include <map>

#include <fmt/format.h>

#include <lightbake/unwrap.h>

namespace lightbake {

std::uint32_t splitDoubleSided(Scene& scene) {
  const std::size_t originals = scene.instances.size();
  std::map<std::uint32_t, std::uint32_t> backMaterial;  // front material -> its back copy
  std::uint32_t made = 0;
  for (std::size_t i = 0; i < originals; ++i) {
    PrimitiveInstance& front = scene.instances[i];
    if (front.backOf >= 0 || front.back >= 0 || front.triangleCount == 0) continue;
    const std::uint32_t material = scene.triangleMaterial[front.firstTriangle];
    if (!scene.materials[material].doubleSided) continue;
    auto [it, fresh] =
        backMaterial.emplace(material, static_cast<std::uint32_t>(scene.materials.size()));
    if (fresh) {
      Material single = scene.materials[material];
      single.doubleSided = false;
      single.name = fmt::format("{} (back)", single.name);
      scene.materials.push_back(std::move(single));
    }
    PrimitiveInstance back = scene.instances[i];
    back.name = fmt::format("{} (back)", front.name);
    back.backOf = static_cast<int>(i);
    back.firstVertex = static_cast<std::uint32_t>(scene.positions.size());
    back.firstTriangle = static_cast<std::uint32_t>(scene.triangles.size());
    for (std::uint32_t v = front.firstVertex; v < front.firstVertex + front.vertexCount; ++v) {
      scene.positions.push_back(scene.positions[v]);
      scene.normals.push_back(-scene.normals[v]);
      scene.texcoords0.push_back(scene.texcoords0[v]);
      if (!scene.texcoords1.empty()) scene.texcoords1.push_back(scene.texcoords1[v]);
      scene.sourceVertex.push_back(scene.sourceVertex[v]);
      if (!scene.vertexBlend.empty()) scene.vertexBlend.push_back(scene.vertexBlend[v]);
    }
    std::map<std::uint32_t, std::uint32_t> surface;  // front surface -> back surface
    const std::uint32_t offset = back.firstVertex - front.firstVertex;
    for (std::uint32_t t = front.firstTriangle; t < front.firstTriangle + front.triangleCount;
         ++t) {
      const glm::uvec3 v = scene.triangles[t] + offset;
      // Reversed (a, c, b): its edges are the front's 2, 1, 0.
      scene.triangles.push_back({v.x, v.z, v.y});
      scene.triangleMaterial.push_back(it->second);
      auto [s, freshSurface] = surface.emplace(scene.triangleSurface[t], scene.surfaceCount);
      if (freshSurface) ++scene.surfaceCount;
      scene.triangleSurface.push_back(s->second);
      scene.triangleInstance.push_back(static_cast<std::uint32_t>(scene.instances.size()));
      scene.triangleDegenerate.push_back(scene.triangleDegenerate[t]);
      if (!scene.triangleHidden.empty()) scene.triangleHidden.push_back(scene.triangleHidden[t]);
      if (!scene.triangleContactEdges.empty()) {
        const std::uint8_t m = scene.triangleContactEdges[t];
        scene.triangleContactEdges.push_back(
            static_cast<std::uint8_t>(((m >> 2) & 1) | (m & 2) | ((m & 1) << 2)));
      }
    }
    front.back = static_cast<int>(scene.instances.size());
    scene.instances.push_back(back);  // `front` may dangle from here on
    ++made;
  }
  return made;
}

}  // namespace lightbake
