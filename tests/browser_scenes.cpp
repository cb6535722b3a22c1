// browser_scenes <out-dir>: writes the scenes that tests/browser_test.sh bakes and shows in
// headless Chromium (through web/lightbake-three) and in `lightbake render`:
//   room.gltf      a 4 m x 4 m room, 2.5 m high, half its ceiling open to the sky, a box on the
//                  floor, a point light; a camera inside
//   room_mixed.gltf  the room with its point light mixed (extras.lightbake.mode), for
//                  bake --shadowmask
//   textured.gltf  a checker-textured floor and cube under the sky and a point light; a camera
// Diffuse materials (metallicFactor 0, roughnessFactor 1), each file self-contained (data URIs).
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <iostream>
#include <vector>

#include <glm/glm.hpp>
#include <glm/gtc/quaternion.hpp>

#include "test_scenes.h"

namespace {

namespace fs = std::filesystem;
using namespace lightbake::test;
using nlohmann::json;

// Adds quad a b c d to `mesh`, wound to face `facing`, with UVs (0,0) (1,0) (1,1) (0,1) x `repeat`.
void addQuad(MeshData& mesh, glm::vec3 a, glm::vec3 b, glm::vec3 c, glm::vec3 d, glm::vec3 facing,
             float repeat = 1.0f) {
  glm::vec2 uv[4] = {{0, 0}, {repeat, 0}, {repeat, repeat}, {0, repeat}};
  if (glm::dot(glm::cross(b - a, c - a), facing) < 0) {
    std::swap(b, d);
    std::swap(uv[1], uv[3]);
  }
  const auto first = static_cast<std::uint32_t>(mesh.positions.size());
  const glm::vec3 corners[4] = {a, b, c, d};
  for (int k = 0; k < 4; ++k) {
    mesh.positions.push_back(corners[k]);
    mesh.normals.push_back(glm::normalize(facing));
    mesh.uv0.push_back(uv[k]);
  }
  for (std::uint32_t k : {0u, 1u, 2u, 0u, 2u, 3u}) mesh.indices.push_back(first + k);
}

// An axis-aligned box from lo to hi, faces outward.
void addBox(MeshData& mesh, glm::vec3 lo, glm::vec3 hi) {
  const glm::vec3 l = lo, h = hi;
  addQuad(mesh, {l.x, h.y, l.z}, {h.x, h.y, l.z}, {h.x, h.y, h.z}, {l.x, h.y, h.z}, {0, 1, 0});
  addQuad(mesh, {l.x, l.y, h.z}, {h.x, l.y, h.z}, {h.x, h.y, h.z}, {l.x, h.y, h.z}, {0, 0, 1});
  addQuad(mesh, {l.x, l.y, l.z}, {h.x, l.y, l.z}, {h.x, h.y, l.z}, {l.x, h.y, l.z}, {0, 0, -1});
  addQuad(mesh, {h.x, l.y, l.z}, {h.x, l.y, h.z}, {h.x, h.y, h.z}, {h.x, h.y, l.z}, {1, 0, 0});
  addQuad(mesh, {l.x, l.y, l.z}, {l.x, l.y, h.z}, {l.x, h.y, h.z}, {l.x, h.y, l.z}, {-1, 0, 0});
}

int diffuse(GltfBuilder& b, glm::vec3 colour, int texture = -1) {
  json pbr = {{"baseColorFactor", {colour.r, colour.g, colour.b, 1.0}},
              {"metallicFactor", 0.0},
              {"roughnessFactor", 1.0}};
  if (texture >= 0) pbr["baseColorTexture"] = {{"index", texture}};
  return b.addMaterial({{"pbrMetallicRoughness", pbr}});
}

// A camera at `eye` looking at `at` (up +Y), 4:3.
void addCamera(GltfBuilder& b, glm::vec3 eye, glm::vec3 at, double yfov) {
  const glm::vec3 back = glm::normalize(eye - at);
  const glm::vec3 right = glm::normalize(glm::cross(glm::vec3(0, 1, 0), back));
  const glm::vec3 up = glm::cross(back, right);
  const glm::mat3 m(right, up, back);  // columns: the camera's x, y, z in the world
  const glm::quat q = glm::quat_cast(m);
  json& cameras = b.json()["cameras"];
  cameras.push_back(
      {{"name", "view"},
       {"type", "perspective"},
       {"perspective",
        {{"yfov", yfov}, {"aspectRatio", 4.0 / 3.0}, {"znear", 0.05}, {"zfar", 50.0}}}});
  b.addNode({{"name", "view"},
             {"camera", cameras.size() - 1},
             {"translation", {eye.x, eye.y, eye.z}},
             {"rotation", {q.x, q.y, q.z, q.w}}});
}

void pointLight(GltfBuilder& b, glm::vec3 at, double candela, bool mixed = false) {
  nlohmann::json light = {{"type", "point"}, {"color", {1.0, 0.95, 0.85}}, {"intensity", candela}};
  if (mixed) light["extras"] = {{"lightbake", {{"mode", "mixed"}}}};
  addLight(b, light, {{"name", "lamp"}, {"translation", {at.x, at.y, at.z}}});
}

// room_mixed.gltf: the room with its lamp a mixed light (bake --shadowmask).
GltfBuilder room(bool mixedLamp = false) {
  GltfBuilder b;
  const float h = 2.5f;
  MeshData floor, walls, warm, box, ceiling;
  addQuad(floor, {-2, 0, -2}, {2, 0, -2}, {2, 0, 2}, {-2, 0, 2}, {0, 1, 0});
  addQuad(walls, {-2, 0, -2}, {2, 0, -2}, {2, h, -2}, {-2, h, -2}, {0, 0, 1});
  addQuad(walls, {-2, 0, 2}, {2, 0, 2}, {2, h, 2}, {-2, h, 2}, {0, 0, -1});
  addQuad(walls, {2, 0, -2}, {2, 0, 2}, {2, h, 2}, {2, h, -2}, {-1, 0, 0});
  addQuad(warm, {-2, 0, -2}, {-2, 0, 2}, {-2, h, 2}, {-2, h, -2}, {1, 0, 0});
  // Half a ceiling: the sky comes in over x > 0.
  addQuad(ceiling, {-2, h, -2}, {0, h, -2}, {0, h, 2}, {-2, h, 2}, {0, -1, 0});
  addBox(box, {-0.6f, 0.0f, -0.9f}, {0.3f, 0.8f, 0.0f});
  floor.material = diffuse(b, {0.55f, 0.55f, 0.5f});
  walls.material = diffuse(b, {0.75f, 0.75f, 0.75f});
  warm.material = diffuse(b, {0.8f, 0.35f, 0.2f});
  ceiling.material = walls.material;
  box.material = diffuse(b, {0.2f, 0.45f, 0.75f});
  b.addNode({{"name", "room"}, {"mesh", b.addMesh({floor, walls, warm, ceiling, box}, "room")}});
  pointLight(b, {-1.2f, 2.0f, 0.8f}, 6.0, mixedLamp);
  addCamera(b, {0.6f, 1.5f, 1.9f}, {-0.4f, 0.6f, -1.0f}, 1.1);
  return b;
}

// An 8 x 8 checker of two colours, 32 x 32 pixels.
std::vector<std::uint8_t> checkerPng() {
  std::vector<std::uint8_t> rgba;
  for (int y = 0; y < 32; ++y)
    for (int x = 0; x < 32; ++x) {
      const bool odd = ((x / 4) + (y / 4)) % 2 != 0;
      for (int c : odd ? std::vector<int>{230, 200, 120, 255} : std::vector<int>{60, 90, 160, 255})
        rgba.push_back(static_cast<std::uint8_t>(c));
    }
  return makePng(32, 32, rgba);
}

GltfBuilder textured() {
  GltfBuilder b;
  const int image = b.addImage(
      {{"uri", "data:image/png;base64," + base64Encode(checkerPng())}, {"mimeType", "image/png"}});
  const int texture = b.addTexture({{"source", image}});
  MeshData floor, cube;
  addQuad(floor, {-2, 0, -2}, {2, 0, -2}, {2, 0, 2}, {-2, 0, 2}, {0, 1, 0}, 2.0f);
  addBox(cube, {-0.5f, 0.0f, -0.5f}, {0.5f, 1.0f, 0.5f});
  floor.material = diffuse(b, {1.0f, 1.0f, 1.0f}, texture);
  cube.material = diffuse(b, {0.9f, 0.8f, 0.8f}, texture);
  b.addNode({{"name", "floor"}, {"mesh", b.addMesh({floor}, "floor")}});
  b.addNode({{"name", "cube"}, {"mesh", b.addMesh({cube}, "cube")}});
  pointLight(b, {1.0f, 1.8f, 1.0f}, 3.0);
  addCamera(b, {2.2f, 1.8f, 2.6f}, {0.0f, 0.3f, 0.0f}, 0.9);
  return b;
}

// A tangent-space normal map of 8 x 8-pixel cells, 32 x 32 pixels: each cell's normals tilted
// 30 degrees towards +u, -u, +v-up or -v-up of the image in turn (n = 2 c / 255 - 1).
std::vector<std::uint8_t> bumpsPng() {
  auto code = [](double v) { return static_cast<std::uint8_t>(std::lround(127.5 * (v + 1.0))); };
  const double s = 0.5, c = std::sqrt(0.75);
  const double tilts[4][2] = {{s, 0}, {-s, 0}, {0, s}, {0, -s}};
  std::vector<std::uint8_t> rgba;
  for (int y = 0; y < 32; ++y)
    for (int x = 0; x < 32; ++x) {
      const double* t = tilts[((x / 8) + 2 * ((y / 8) % 2)) % 4];
      for (std::uint8_t v : {code(t[0]), code(t[1]), code(c), std::uint8_t(255)}) rgba.push_back(v);
    }
  return makePng(32, 32, rgba);
}

// The textured scene's floor with a normal map too, for directional light maps (--directional
// sh): the bumps show in the baked light.
GltfBuilder bumpy() {
  GltfBuilder b;
  const int image = b.addImage(
      {{"uri", "data:image/png;base64," + base64Encode(bumpsPng())}, {"mimeType", "image/png"}});
  const int texture = b.addTexture({{"source", image}});
  MeshData floor, cube;
  addQuad(floor, {-2, 0, -2}, {2, 0, -2}, {2, 0, 2}, {-2, 0, 2}, {0, 1, 0}, 2.0f);
  addBox(cube, {-0.5f, 0.0f, -0.5f}, {0.5f, 1.0f, 0.5f});
  floor.material = diffuse(b, {0.9f, 0.9f, 0.9f});
  b.json()["materials"][static_cast<std::size_t>(floor.material)]["normalTexture"] = {
      {"index", texture}};
  cube.material = diffuse(b, {0.9f, 0.8f, 0.8f});
  b.addNode({{"name", "floor"}, {"mesh", b.addMesh({floor}, "floor")}});
  b.addNode({{"name", "cube"}, {"mesh", b.addMesh({cube}, "cube")}});
  pointLight(b, {1.0f, 1.2f, 0.6f}, 3.0);
  addCamera(b, {2.2f, 1.8f, 2.6f}, {0.0f, 0.3f, 0.0f}, 0.9);
  return b;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: browser_scenes <out-dir>\n";
    return 2;
  }
  const fs::path out = argv[1];
  fs::create_directories(out);
  room().writeGltf(out / "room.gltf", true);
  room(true).writeGltf(out / "room_mixed.gltf", true);
  textured().writeGltf(out / "textured.gltf", true);
  bumpy().writeGltf(out / "bumpy.gltf", true);
  std::cout << "wrote " << (out / "room.gltf").string() << ", " << (out / "textured.gltf").string()
            << "\n";
  return 0;
}
