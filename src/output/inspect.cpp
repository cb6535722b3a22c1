// `lightbake inspect`: what a scene holds, as text or JSON.
#include <cmath>
#include <map>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <lightbake/output.h>

namespace lightbake {

namespace {

const char* lightTypeName(LightType t) {
  switch (t) {
    case LightType::Point:
      return "point";
    case LightType::Spot:
      return "spot";
    default:
      return "directional";
  }
}

nlohmann::json summary(const Scene& scene) {
  glm::vec3 lo, hi;
  scene.bounds(lo, hi);
  double area = 0.0;
  for (std::size_t t = 0; t < scene.triangles.size(); ++t) {
    if (scene.triangleDegenerate[t]) continue;
    const glm::uvec3 v = scene.triangles[t];
    const glm::dvec3 a(scene.positions[v.x]), b(scene.positions[v.y]), c(scene.positions[v.z]);
    area += 0.5 * glm::length(glm::cross(b - a, c - a));
  }
  std::map<std::uint32_t, std::uint32_t> trianglesPerMaterial;
  for (std::uint32_t m : scene.triangleMaterial) ++trianglesPerMaterial[m];

  nlohmann::json j;
  j["file"] = scene.sourcePath;
  j["triangles"] = scene.triangles.size();
  j["vertices"] = scene.positions.size();
  j["surfaces"] = scene.surfaceCount;
  j["instances"] = scene.instances.size();
  j["degenerateTriangles"] = scene.stats.degenerateTriangles;
  j["zeroAreaTriangles"] = scene.stats.zeroAreaTriangles;
  j["repairedNormals"] = scene.stats.repairedNormals;
  j["repairedTexcoords"] = scene.stats.repairedTexcoords;
  j["ignoredPrimitives"] = scene.stats.ignoredPrimitives;
  j["surfaceAreaSquareMetres"] = area;
  j["bounds"] = {{"min", {lo.x, lo.y, lo.z}}, {"max", {hi.x, hi.y, hi.z}}};
  j["materials"] = nlohmann::json::array();
  for (std::size_t m = 0; m < scene.materials.size(); ++m) {
    const Material& mat = scene.materials[m];
    const glm::vec3 e = mat.emission();
    j["materials"].push_back(
        {{"name", mat.name},
         {"triangles", trianglesPerMaterial[static_cast<std::uint32_t>(m)]},
         {"baseColor",
          {mat.baseColorFactor.r, mat.baseColorFactor.g, mat.baseColorFactor.b,
           mat.baseColorFactor.a}},
         {"baseColorTexture",
          mat.baseColorTexture.image >= 0 ? scene.images[mat.baseColorTexture.image].name : ""},
         {"emission", {e.r, e.g, e.b}},
         {"doubleSided", mat.doubleSided}});
  }
  j["lights"] = nlohmann::json::array();
  for (const Light& l : scene.lights)
    j["lights"].push_back({{"name", l.name},
                           {"type", lightTypeName(l.type)},
                           {"color", {l.color.r, l.color.g, l.color.b}},
                           {"intensity", l.intensity},
                           {"position", {l.position.x, l.position.y, l.position.z}},
                           {"direction", {l.direction.x, l.direction.y, l.direction.z}}});
  j["cameras"] = nlohmann::json::array();
  for (const Camera& c : scene.cameras)
    j["cameras"].push_back({{"name", c.name}, {"perspective", c.perspective}});
  j["images"] = scene.images.size();
  j["warnings"] = scene.warnings;
  return j;
}

}  // namespace

std::string describeSceneJson(const Scene& scene) {
  return summary(scene).dump(2) + "\n";
}

std::string describeScene(const Scene& scene) {
  const nlohmann::json j = summary(scene);
  std::string out = fmt::format("{}\n", scene.sourcePath);
  out += fmt::format("  triangles   {} ({} degenerate: {} of zero area, {} collinear)\n",
                     scene.triangles.size(), scene.stats.degenerateTriangles,
                     scene.stats.zeroAreaTriangles,
                     scene.stats.degenerateTriangles - scene.stats.zeroAreaTriangles);
  out += fmt::format("  vertices    {}\n", scene.positions.size());
  out += fmt::format("  surfaces    {}\n", scene.surfaceCount);
  out += fmt::format("  instances   {}\n", scene.instances.size());
  out += fmt::format("  area        {:.4g} m^2\n", j["surfaceAreaSquareMetres"].get<double>());
  glm::vec3 lo, hi;
  scene.bounds(lo, hi);
  out += fmt::format("  bounds      ({:.4g}, {:.4g}, {:.4g}) .. ({:.4g}, {:.4g}, {:.4g})\n", lo.x,
                     lo.y, lo.z, hi.x, hi.y, hi.z);
  if (scene.stats.repairedNormals || scene.stats.repairedTexcoords)
    out += fmt::format("  repaired    {} normals, {} texture coordinates (NaN, Inf or zero)\n",
                       scene.stats.repairedNormals, scene.stats.repairedTexcoords);
  out += fmt::format("  materials   {}\n", scene.materials.size());
  for (const auto& m : j["materials"]) {
    const auto& c = m["baseColor"];
    const auto& e = m["emission"];
    out += fmt::format("    {:<20} {:>7} tris  base ({:.3g}, {:.3g}, {:.3g})",
                       m["name"].get<std::string>(), m["triangles"].get<unsigned>(),
                       c[0].get<double>(), c[1].get<double>(), c[2].get<double>());
    if (e[0].get<double>() + e[1].get<double>() + e[2].get<double>() > 0)
      out += fmt::format("  emits ({:.3g}, {:.3g}, {:.3g})", e[0].get<double>(), e[1].get<double>(),
                         e[2].get<double>());
    if (!m["baseColorTexture"].get<std::string>().empty())
      out += "  texture " + m["baseColorTexture"].get<std::string>();
    out += "\n";
  }
  out += fmt::format("  lights      {}\n", scene.lights.size());
  for (const Light& l : scene.lights)
    out += fmt::format("    {:<20} {:<11} intensity {:.4g}\n", l.name, lightTypeName(l.type),
                       l.intensity);
  out += fmt::format("  cameras     {}\n", scene.cameras.size());
  for (const std::string& w : scene.warnings) out += fmt::format("  warning: {}\n", w);
  return out;
}

}  // namespace lightbake
