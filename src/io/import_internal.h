// Pieces shared by the importers (private to src/io).
#pragma once

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <lightbake/io.h>
#include <lightbake/scene.h>

#include "core/memory_budget.h"
#include "io/gltf_document.h"

namespace lightbake {

// Each importer charges `budget` (memory.h) before its large allocations.
Scene importGltf(const std::filesystem::path& path, const std::vector<std::uint8_t>& bytes,
                 const LoadOptions& options, MemoryBudget& budget);
Scene importObj(const std::filesystem::path& path, const LoadOptions& options,
                MemoryBudget& budget);

// What a scene holds per vertex and per triangle (Scene's arrays, surfaces included), doubled
// for what reading and finishing it take on the way (the source's floats, generated normals):
// measured peaks stay below this (docs/ALGORITHMS.md, "Memory budgets").
constexpr std::uint64_t kSceneBytesPerVertex = 2 * 44;
constexpr std::uint64_t kSceneBytesPerTriangle = 2 * 29;

// Decodes a texture (PNG or JPEG bytes) for `what` ("images[2] ('wall.png')"), within `budget`:
// its declared size is read from its header and charged before it is decoded; one larger than
// options.maxTextureSize is halved until it fits, with a warning in `warnings`. Returns false
// (with `why`) for bytes that are not a decodable PNG or JPEG; throws Error when the texture
// does not fit in the budget.
bool decodeTexture(const std::uint8_t* bytes, std::size_t size, const std::string& what,
                   const LoadOptions& options, MemoryBudget& budget, Image& out, std::string& why,
                   std::vector<std::string>& warnings);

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
