// The export's last tidy-up (gltf_export.cpp): what nothing references any more goes, and the
// binary buffer keeps only the bytes of the buffer views that remain.
#pragma once

#include <cstdint>
#include <vector>

#include <nlohmann/json.hpp>

namespace lightbake {

// Removes from `doc` the accessors, buffer views, images, textures and samplers that no part of
// the document references (following glTF 2.0's references, texture infos by the rule of
// "...Texture" / MOZ_lightmap / extras.lightbake.validityTexture keys, and
// EXT_mesh_gpu_instancing's attributes), renumbers every reference to those that stay, and rebuilds
// `bin` (buffer 0, which every view must be on) from the kept views' bytes, each range keeping its
// offset modulo 16 so that every alignment holds. A document that uses an extension outside the
// ones whose references are known (kPruneKnownExtensions in the .cpp) is left whole: its references
// could not be followed. Returns the number of objects removed.
std::size_t pruneUnreferenced(nlohmann::json& doc, std::vector<std::uint8_t>& bin);

}  // namespace lightbake
