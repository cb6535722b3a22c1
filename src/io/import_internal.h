// Pieces shared by the importers (private to src/io).
#pragma once

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <lightbake/scene.h>

#include "io/gltf_document.h"

namespace lightbake {

Scene importGltf(const std::filesystem::path& path, const std::vector<std::uint8_t>& bytes);
Scene importObj(const std::filesystem::path& path);

// Groups the triangles of each primitive instance into surfaces (polygons): edge-connected,
// coplanar triangles of one material share an ID. OBJ faces come with their own IDs and are
// left as they are when `keepExisting` is set.
void assignSurfaces(Scene& scene, bool keepExisting);

// Flags zero-area triangles, fills the stats, and refuses a scene with nothing to light.
void finishScene(Scene& scene);

// A glTF document for a scene that came from elsewhere (OBJ): one node and mesh per
// PrimitiveInstance::mesh, one primitive per instance, materials from Scene::materials.
// `imageBytes`/`imageUris` give the encoded textures, by Scene::images index.
std::shared_ptr<SourceDocument> documentFromScene(const Scene& scene,
                                                  std::vector<std::vector<std::uint8_t>> imageBytes,
                                                  const std::vector<std::string>& imageUris);

}  // namespace lightbake
