// The scene model every stage reads: world-space triangles, materials, lights, cameras, and the
// link back to the source document so that export can write onto the original structure.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include <lightbake/lightmap_encoding.h>

namespace lightbake {

// An 8-bit RGBA image as stored in the file (colour textures are sRGB-encoded).
struct Image {
  std::string name;  // URI or image name, for messages
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> rgba;  // width * height * 4 bytes, rows top to bottom
};

enum class WrapMode { Repeat, ClampToEdge, MirroredRepeat };

struct TextureRef {
  int image = -1;    // index into Scene::images; -1 means no texture
  int texCoord = 0;  // which TEXCOORD_n set samples it (0, or 1 for light maps)
  WrapMode wrapS = WrapMode::Repeat;
  WrapMode wrapT = WrapMode::Repeat;
};

enum class AlphaMode { Opaque, Mask, Blend };

// What a surface without a material is: diffuse grey 0.8, Blender's default surface. glTF's
// default material is white, but an albedo of 1 gives light no end (a bounce loses nothing), so
// a scene without materials would bake brighter than any real one, and slowly; the export gives
// such primitives a material of this colour, so that an engine shows what was baked.
inline constexpr float kDefaultAlbedo = 0.8f;

// A glTF metallic-roughness material, reduced to what light transport needs.
struct Material {
  std::string name;
  glm::vec4 baseColorFactor{1.0f};  // linear
  TextureRef baseColorTexture;
  glm::vec3 emissiveFactor{0.0f};  // linear
  TextureRef emissiveTexture;
  float emissiveStrength = 1.0f;  // KHR_materials_emissive_strength
  AlphaMode alphaMode = AlphaMode::Opaque;
  float alphaCutoff = 0.5f;
  bool doubleSided = false;
  int sourceMaterial = -1;  // glTF material index; -1 for the default material
  // A baked light map (MOZ_lightmap, at TEXCOORD_1): a texel decodes to t (lightmapEncoding, from
  // extras.lightbake.lightmapEncoding / lightmapScale / lightmapRgbmRange; without them linear
  // with scale = intensity / pi), and t x lightmapIntensity is the irradiance E, so diffuse
  // radiance = albedo / pi x E, as three.js reads it (decodeLightmapTexel in encode.h).
  TextureRef lightmapTexture;
  float lightmapIntensity = 1.0f;
  LightmapEncoding lightmapEncoding;
  // The bake's validity mask for that light map (extras.lightbake.validityTexture, at
  // TEXCOORD_1): 255 valid, 128 covered but invalid (inside geometry), 0 not covered.
  TextureRef validityTexture;
  // A directional light map for that light map (extras.lightbake.directionalTexture, at
  // TEXCOORD_1, with extras.lightbake.directional "sh-l1-luminance"): texel c holds
  // r = 2 c / 255 - 1, LightmapPage::directional (bake.h).
  TextureRef directionalTexture;
  // A shadow mask for that light map (extras.lightbake.shadowMaskTexture, at TEXCOORD_1): RGBA,
  // channel c = the unoccluded fraction of the light whose Light::shadowMaskChannel is c.
  TextureRef shadowMaskTexture;
  // The tangent-space normal map (normalTexture, at TEXCOORD_0; linear RGB, n = 2 c - 1 with x
  // and y times normalScale), read by `render` with a directional light map.
  TextureRef normalTexture;
  float normalScale = 1.0f;

  // Emitted radiance for an untextured point: emissiveFactor x emissiveStrength (W/(sr m^2)-like
  // glTF units, linear).
  glm::vec3 emission() const { return emissiveFactor * emissiveStrength; }
};

enum class LightType { Point, Spot, Directional };

// How a light is baked (extras.lightbake.mode on the light or its node): "baked" (the
// default: direct and indirect light in the light map) or "mixed": with BakeOptions::shadowmask
// its direct light is left out of the light map and its visibility goes to a channel of the
// shadow-mask pages instead, for an engine to light it in real time times the mask; its
// indirect light stays in the light map. Without --shadowmask a mixed light bakes as baked.
enum class LightMode { Baked, Mixed };

// A KHR_lights_punctual light placed in the world.
struct Light {
  std::string name;
  LightType type = LightType::Point;
  glm::vec3 color{1.0f};                   // linear
  float intensity = 1.0f;                  // candela (point, spot) or lux (directional)
  float rangeMetres = 0.0f;                // 0: infinite
  float innerConeAngle = 0.0f;             // radians, spot only
  float outerConeAngle = 0.7853981634f;    // radians, spot only (pi/4 by default)
  glm::vec3 position{0.0f};                // world space (point, spot)
  glm::vec3 direction{0.0f, 0.0f, -1.0f};  // world space, unit: where the light points
  float radiusMetres = 0.0f;  // point/spot soft-shadow size, from extras.lightbake.radius
  // Directional soft-shadow size (the sun's is about 0.53 degrees), from
  // extras.lightbake.angularDiameter in degrees.
  float angularDiameterRadians = 0.0f;
  LightMode mode = LightMode::Baked;
  // The channel (0..3) of the materials' shadowMaskTexture holding this light's shadows, from
  // extras.lightbake.shadowMaskChannel of its node or light (a `bake --shadowmask` wrote it);
  // -1: none. `render` draws such a light's direct light times the mask.
  int shadowMaskChannel = -1;
  int sourceNode = -1;
  int sourceLight = -1;  // index in KHR_lights_punctual's lights
};

struct Camera {
  std::string name;
  bool perspective = true;
  float yfovRadians = 0.8f;
  float aspectRatio = 0.0f;  // 0: unspecified, use the image's
  float znear = 0.01f;
  float zfar = 0.0f;                // 0: infinite
  float xmag = 1.0f, ymag = 1.0f;   // orthographic half extents
  glm::mat4 worldFromCamera{1.0f};  // the camera looks down its local -Z, +Y up
  int sourceNode = -1;
};

// One placement of one source primitive: a glTF (node, mesh, primitive) or an OBJ material group.
// Its vertices and triangles are contiguous ranges of the Scene arrays.
struct PrimitiveInstance {
  std::string name;    // node name (glTF) or group name (OBJ)
  int node = -1;       // glTF node index
  int mesh = -1;       // glTF mesh index
  int primitive = -1;  // index in the mesh's primitives
  std::uint32_t firstVertex = 0, vertexCount = 0;
  std::uint32_t firstTriangle = 0, triangleCount = 0;
  std::uint32_t sourceVertexCount = 0;  // vertices of the source primitive's attributes
  glm::mat4 worldFromLocal{1.0f};
  bool flipsWinding = false;  // negative-determinant transform: triangles were reversed
  float texelScale = 1.0f;    // extras.lightbake.texelScale (or lightmapScale) of node x mesh
  // Per-object bake flags: extras.lightbake.castShadows / receiveLightmap / contributeGI on the
  // node, any of its ancestors or the mesh (false anywhere is false); LoadOptions::exclude
  // (`--exclude`) turns all three off. README "Per-object bake flags".
  //   castShadows false: no ray of the bake sees it (no shadow, no light bounced or emitted
  //     off it), as if it were not there; it still gets its light map.
  //   receiveLightmap false: no light-map UVs and no light map; rays still see it (it casts
  //     shadows and light bounces off it).
  //   contributeGI false: light does not bounce off it (paths end there); it casts shadows.
  bool castShadows = true, receiveLightmap = true, contributeGI = true;
  bool excluded = false;  // named by LoadOptions::exclude (or under a node it names)
  // The light-map page its TEXCOORD_1 was packed for, and that page's size (0: not recorded),
  // from extras.lightbake.lightmapPage / lightmapPageSize of the primitive.
  int lightmapPage = 0;
  glm::ivec2 lightmapPageSize{0};
  // splitDoubleSided (unwrap.h): this instance is the back side of instance `backOf` (its
  // triangles reversed, its material single-sided; never ray traced: the original stands for
  // both sides), or has its back side in instance `back`. -1: neither.
  int backOf = -1;
  int back = -1;
};

struct ImportStats {
  std::uint32_t sourceTriangles = 0;  // triangles read (strips and fans converted)
  // Degenerate triangles are kept for export and left out of later stages: zero area, or
  // collinear up to float rounding (a height below 1e-6 of their distance from the origin).
  std::uint32_t degenerateTriangles = 0;
  std::uint32_t zeroAreaTriangles = 0;  // of those, exactly zero area in the file
  std::uint32_t repairedNormals = 0;    // zero or NaN normals in the file, replaced by face normals
  std::uint32_t repairedTexcoords = 0;  // NaN/Inf texture coordinates replaced by 0
  std::uint32_t ignoredPrimitives = 0;  // points and lines
};

// An equirectangular sky: +Y up at the top row, longitude 0 (the image's middle column) looking
// down -Z, increasing towards +X. Linear RGB radiance.
struct EnvironmentMap {
  int width = 0, height = 0;
  std::vector<glm::vec3> radiance;  // row-major, top row first
  glm::vec3 lookup(const glm::vec3& direction) const;
};

class SourceDocument;  // the parsed source file, kept opaque; see io.h

struct Scene {
  // Per vertex, world space.
  std::vector<glm::vec3> positions;
  std::vector<glm::vec3> normals;     // unit shading normals
  std::vector<glm::vec2> texcoords0;  // TEXCOORD_0, (0,0) where absent
  std::vector<glm::vec2> texcoords1;  // TEXCOORD_1 (existing light-map UVs); empty unless every
                                      // primitive has one
  std::vector<std::uint32_t> sourceVertex;  // index into the instance's source vertex arrays
  // Per vertex, where cutAtContacts (unwrap.h) made vertices: the source vertices (of the same
  // instance) that each one blends, with weights summing to 1; a vertex of the file is itself
  // with weight 1. Empty when no vertex was made; export interpolates the attributes through it.
  struct VertexBlend {
    std::uint32_t source[3] = {0, 0, 0};
    float weight[3] = {1.0f, 0.0f, 0.0f};
  };
  std::vector<VertexBlend> vertexBlend;

  // Per triangle.
  std::vector<glm::uvec3> triangles;  // indices into the vertex arrays, counter-clockwise front
  std::vector<std::uint32_t> triangleMaterial;   // index into materials
  std::vector<std::uint32_t> triangleSurface;    // surface (polygon) ID, dense from 0
  std::vector<std::uint32_t> triangleInstance;   // index into instances
  std::vector<std::uint8_t> triangleDegenerate;  // 1: zero area, skip in later stages
  // Bit e set: the triangle's edge e (corners e -> e + 1) lies where other geometry stands on
  // or passes through the surface (cutAtContacts, unwrap.h), so no chart and no stitched seam
  // crosses it. Empty: no such edge.
  std::vector<std::uint8_t> triangleContactEdges;
  // 1: the triangle lies in a piece that contact cuts closed off inside solid geometry (the
  // floor under a box: cutAtContacts, unwrap.h), seen by neither eye nor light; it gets no
  // chart and no texels, and export collapses its TEXCOORD_1 onto one point. Empty: none.
  std::vector<std::uint8_t> triangleHidden;

  std::vector<Material> materials;
  std::vector<Image> images;
  std::vector<Light> lights;
  std::vector<Camera> cameras;
  std::vector<PrimitiveInstance> instances;
  std::uint32_t surfaceCount = 0;

  std::string sourcePath;  // the file the scene came from, for messages
  std::vector<std::string> warnings;
  ImportStats stats;
  std::shared_ptr<const SourceDocument> source;  // for lossless export

  std::size_t vertexCount() const { return positions.size(); }
  std::size_t triangleCount() const { return triangles.size(); }
  // World-space bounds of all vertices of non-degenerate triangles.
  void bounds(glm::vec3& lo, glm::vec3& hi) const;
};

}  // namespace lightbake
