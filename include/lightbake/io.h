// Reading scenes (glTF 2.0, OBJ + MTL) and writing them back as glTF with light-map UVs and
// light maps.
//
// Contract: every function that reads a file throws lightbake::Error naming the file, the element
// and the problem for anything malformed, and never crashes on untrusted input. Writes are
// atomic (files.h). Export options that do not fit the scene (UVs for other triangles, fewer
// light maps than pages) are a caller's bug: CheckFailure (error.h). What goes into the light-map
// PNGs is output's (encode.h, output.h); this writes the bytes it is given.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <lightbake/files.h>
#include <lightbake/lightmap_encoding.h>
#include <lightbake/pack.h>
#include <lightbake/scene.h>

namespace lightbake {

struct LoadOptions {
  // What the import may allocate (memory.h); 0: defaultMemoryLimit(). Checked before each large
  // allocation against an estimate from the file's declared counts: its size, its buffers, each
  // image's width and height, and the vertices and triangles that its nodes place.
  std::uint64_t memoryLimit = 0;
  // Textures wider or taller than this are halved (box filter) until they fit, with a warning:
  // the bake reads albedo per light-map texel and the preview per pixel, so finer detail is
  // never seen, and a 16384^2 texture takes 1 GiB. Exported files keep the original image.
  int maxTextureSize = 4096;
  // Names of glTF nodes (and of everything under them) or OBJ groups to leave out of the bake
  // (`--exclude`): PrimitiveInstance::excluded, with castShadows, receiveLightmap and
  // contributeGI off. A name that matches nothing throws Error.
  std::vector<std::string> exclude;
};

// Loads a .gltf, .glb or .obj file into world space. Throws lightbake::Error, naming the file,
// the element and the problem, for anything malformed or past options.memoryLimit; never crashes
// on untrusted input. Recoverable problems (a missing texture, points and lines, degenerate
// triangles, a texture downscaled) are recorded in Scene::warnings and Scene::stats instead.
Scene loadScene(const std::filesystem::path& path, const LoadOptions& options = {});

struct ExportOptions {
  const LightmapUVs* uvs = nullptr;  // null: write the document back without TEXCOORD_1
  // Encoded light-map images (PNG bytes), one per page. When given, each material gets a
  // MOZ_lightmap extension pointing at its page's image.
  std::vector<std::vector<std::uint8_t>> pagePngs;
  float lightmapIntensity = 1.0f;  // MOZ_lightmap "intensity": lightmapIntensity (encode.h)
  // How the PNGs store E/pi (lightmap_encoding.h). Each lit material records it in
  // extras.lightbake: {"lightmapEncoding": "linear" | "srgb" | "rgbm", "lightmapScale": scale,
  // and for rgbm "lightmapRgbmRange": range}, so that a reader can decode the texels.
  LightmapEncoding lightmapEncoding;
  // Each page's size in texels, recorded beside lightmapPage in the primitives' extras (as
  // lightmapPageSize) so that a later `bake --keep-uv` rasterizes at the packed resolution.
  std::vector<glm::ivec2> pageSizes;
  // Optional: each page's validity mask (encodeValidityPng), one per page or none. Each becomes
  // a texture that the page's materials name in extras.lightbake.validityTexture, for
  // `lightbake render --show validity`.
  std::vector<std::vector<std::uint8_t>> pageValidityPngs;
  // Optional: each page's directional light map (LightmapPage::directional r as an RGB PNG,
  // c = 255 (r + 1) / 2), one per page or none. Each becomes a texture that the page's
  // materials name in extras.lightbake.directionalTexture ({"index": t, "texCoord": 1}, beside
  // "directional": "sh-l1-luminance"), for normal-mapped shading (README "Directional light
  // maps").
  std::vector<std::vector<std::uint8_t>> pageDirectionalPngs;
  // Optional: the light probes file beside the scene (probes.h), named on every scene as
  // extras.lightbake.probes = {"uri": probesUri}; empty: none (one from an earlier bake removed).
  std::string probesUri;
  // Optional (`--shadowmask`): each page's shadow mask (LightmapPage::shadowMask as an RGBA
  // PNG, linear, c = 255 v), one per page or none. Each becomes a texture that the page's
  // materials name in extras.lightbake.shadowMaskTexture ({"index": t, "texCoord": 1}), and
  // each light in shadowMaskLights gets extras.lightbake.shadowMaskChannel (0..3: R, G, B, A)
  // on its node and, when no other node places it with another channel, on its
  // KHR_lights_punctual light (README "Shadowmask").
  std::vector<std::vector<std::uint8_t>> pageShadowMaskPngs;
  struct ShadowMaskLight {
    int node = -1;   // glTF node placing the light (Light::sourceNode)
    int light = -1;  // KHR_lights_punctual light index (Light::sourceLight)
    int channel = 0;
  };
  std::vector<ShadowMaskLight> shadowMaskLights;
};

// Writes `scene`'s source document to `path` (.glb or .gltf + .bin, by extension), keeping
// everything it held (nodes, materials, animations, skins, extensions, extras) and adding what
// `options` asks for. A mesh placed by several nodes is duplicated so that each placement gets
// its own light-map UVs; a primitive whose triangles lie on several pages is split into one
// primitive per page, recorded in its extras as {"lightbake": {"lightmapPage": k}}.
// Written atomically: the file appears complete or not at all. Throws Error when `path` (or
// its .bin) is one of the scene's input files; CheckFailure for a Scene without a source
// document (one that loadScene did not make).
void writeGltf(const Scene& scene, const std::filesystem::path& path,
               const ExportOptions& options = {});

// The files writeGltf writes (the .glb, or the .gltf first and then its .bin), encoded but not
// written, so that a caller can write them in one set with others (writeFilesAtomic).
std::vector<PendingFile> encodeGltf(const Scene& scene, const std::filesystem::path& path,
                                    const ExportOptions& options = {});

// The files `scene` was read from: the scene file and the external buffers and images it names.
std::vector<std::filesystem::path> sceneInputFiles(const Scene& scene);

// Throws Error, naming both, when one of `outputs` is one of the scene's input files (the same
// file, also through another path or a link), so that no write replaces what it was made from.
void checkNotOverwritingInputs(const Scene& scene,
                               const std::vector<std::filesystem::path>& outputs);

// Reads an equirectangular sky from a Radiance .hdr (RGBE, flat or run-length, "-Y H +X W",
// at most 32768 a side and 2^27 pixels). The whole file is checked before it is decoded, so a
// truncated or corrupt one is an Error naming the file, returned at once, never a hang or a
// huge allocation; so is anything else (a PNG named .hdr, an image of 0 rows).
EnvironmentMap loadEnvironmentMap(const std::filesystem::path& path);

}  // namespace lightbake
