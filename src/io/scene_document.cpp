// A glTF document synthesized from a Scene, for sources that are not glTF (OBJ), so that export
// has one path for every input.
#include <fmt/format.h>

#include "io/gltf_builder.h"
#include "io/import_internal.h"

namespace lightbake {

std::shared_ptr<SourceDocument> documentFromScene(const Scene& scene,
                                                  std::vector<std::vector<std::uint8_t>> imageBytes,
                                                  const std::vector<std::string>& imageUris) {
  auto document = std::make_shared<SourceDocument>();
  document->path = scene.sourcePath;
  nlohmann::json& doc = document->json;
  doc = {{"asset", {{"version", "2.0"}, {"generator", "lightbake"}}}};
  document->buffers.resize(1);
  GltfBufferWriter writer(doc, document->buffers[0]);

  // Images embedded as buffer views; their encoded bytes stay available for export.
  std::vector<int> textureOfImage(scene.images.size(), -1);
  for (std::size_t i = 0; i < scene.images.size() && i < imageBytes.size(); ++i) {
    if (imageBytes[i].empty()) continue;
    const char* mime = imageMimeType(imageBytes[i]);
    if (!*mime) continue;  // decodable by stb but not a glTF image type (e.g. TGA)
    const int view = writer.addView(imageBytes[i].data(), imageBytes[i].size());
    nlohmann::json image = {{"bufferView", view}, {"mimeType", mime}};
    if (i < imageUris.size()) image["name"] = imageUris[i];
    const int imageIndex = writer.append("images", std::move(image));
    textureOfImage[i] = writer.append("textures", {{"source", imageIndex}});
  }
  document->imageBytes.assign(doc.contains("images") ? doc["images"].size() : 0, {});
  for (std::size_t i = 0, k = 0; i < scene.images.size() && i < imageBytes.size(); ++i)
    if (textureOfImage[i] >= 0) document->imageBytes[k++] = std::move(imageBytes[i]);

  bool emissiveStrength = false;
  for (const Material& m : scene.materials) {
    nlohmann::json pbr = {
        {"baseColorFactor",
         {m.baseColorFactor.r, m.baseColorFactor.g, m.baseColorFactor.b, m.baseColorFactor.a}},
        {"metallicFactor", 0.0},
        {"roughnessFactor", 1.0}};
    const auto textureOf = [&](const TextureRef& t) {
      return t.image >= 0 && static_cast<std::size_t>(t.image) < textureOfImage.size()
                 ? textureOfImage[static_cast<std::size_t>(t.image)]
                 : -1;
    };
    if (textureOf(m.baseColorTexture) >= 0)
      pbr["baseColorTexture"] = {{"index", textureOf(m.baseColorTexture)}};
    nlohmann::json material = {{"name", m.name}, {"pbrMetallicRoughness", pbr}};
    if (m.emissiveFactor != glm::vec3(0.0f))
      material["emissiveFactor"] = {m.emissiveFactor.r, m.emissiveFactor.g, m.emissiveFactor.b};
    if (textureOf(m.emissiveTexture) >= 0)
      material["emissiveTexture"] = {{"index", textureOf(m.emissiveTexture)}};
    if (m.emissiveStrength != 1.0f) {
      material["extensions"]["KHR_materials_emissive_strength"] = {
          {"emissiveStrength", m.emissiveStrength}};
      emissiveStrength = true;
    }
    if (m.alphaMode == AlphaMode::Blend) material["alphaMode"] = "BLEND";
    if (m.alphaMode == AlphaMode::Mask) {
      material["alphaMode"] = "MASK";
      material["alphaCutoff"] = m.alphaCutoff;
    }
    if (m.doubleSided) material["doubleSided"] = true;
    writer.append("materials", std::move(material));
  }
  if (emissiveStrength) doc["extensionsUsed"] = {"KHR_materials_emissive_strength"};

  // Meshes and nodes, one per PrimitiveInstance::mesh, primitives in instance order.
  std::vector<int> roots;
  for (const PrimitiveInstance& inst : scene.instances) {
    nlohmann::json& meshes = doc["meshes"];
    while (meshes.size() <= static_cast<std::size_t>(inst.mesh)) {
      meshes.push_back({{"primitives", nlohmann::json::array()}});
      doc["nodes"].push_back({{"mesh", meshes.size() - 1}});
      roots.push_back(static_cast<int>(meshes.size() - 1));
    }
    if (!inst.name.empty()) {
      meshes[static_cast<std::size_t>(inst.mesh)]["name"] = inst.name;
      doc["nodes"][static_cast<std::size_t>(inst.mesh)]["name"] = inst.name;
    }
    const auto begin = scene.positions.begin() + inst.firstVertex;
    const std::vector<glm::vec3> positions(begin, begin + inst.vertexCount);
    const auto nbegin = scene.normals.begin() + inst.firstVertex;
    const std::vector<glm::vec3> normals(nbegin, nbegin + inst.vertexCount);
    const auto tbegin = scene.texcoords0.begin() + inst.firstVertex;
    const std::vector<glm::vec2> texcoords(tbegin, tbegin + inst.vertexCount);
    std::vector<std::uint32_t> indices;
    for (std::uint32_t t = inst.firstTriangle; t < inst.firstTriangle + inst.triangleCount; ++t)
      for (int k = 0; k < 3; ++k) indices.push_back(scene.triangles[t][k] - inst.firstVertex);
    nlohmann::json attributes = {
        {"POSITION", writer.addFloatAccessor(positions, gl::kArrayBuffer, /*bounds=*/true)},
        {"NORMAL", writer.addFloatAccessor(normals, gl::kArrayBuffer, false)},
        {"TEXCOORD_0", writer.addFloatAccessor(texcoords, gl::kArrayBuffer, false)}};
    nlohmann::json primitive = {{"attributes", attributes},
                                {"indices", writer.addIndices(indices)},
                                {"material", scene.triangleMaterial[inst.firstTriangle]}};
    meshes[static_cast<std::size_t>(inst.mesh)]["primitives"].push_back(std::move(primitive));
  }
  doc["scenes"] = {{{"nodes", roots}}};
  doc["scene"] = 0;
  writer.align(4);
  doc["buffers"] = {{{"byteLength", document->buffers[0].size()}}};
  return document;
}

}  // namespace lightbake
