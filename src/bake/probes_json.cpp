// probes.json and probe points files (probes.h): the probes with their SH convention spelled
// out, read back for `lightbake render --probe-test`.
#include <cmath>
#include <fstream>
#include <sstream>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <lightbake/error.h>
#include <lightbake/probes.h>

namespace lightbake {

namespace {

const char* placementName(ProbePlacement p) {
  switch (p) {
    case ProbePlacement::Auto:
      return "auto";
    case ProbePlacement::Grid:
      return "grid";
    case ProbePlacement::Points:
      return "points";
  }
  return "auto";
}

nlohmann::json convention() {
  nlohmann::json c;
  c["quantity"] =
      "radiance: L_k = integral over the sphere of L(w) Y_k(w) dw, linear RGB, the light "
      "maps' units";
  c["basis"] = "real orthonormal spherical harmonics to l = 2, world coordinates (glTF, +Y up)";
  c["order"] = "k = l (l + 1) + m: Y00, Y1-1, Y10, Y11, Y2-2, Y2-1, Y20, Y21, Y22";
  c["functions"] = {
      "0.282095",     "0.488603 y",           "0.488603 z",   "0.488603 x",          "1.092548 x y",
      "1.092548 y z", "0.315392 (3 z^2 - 1)", "1.092548 x z", "0.546274 (x^2 - y^2)"};
  c["irradiance"] =
      "E(n) = sum_k A_l L_k Y_k(n) with the cosine lobe's constants A_l (Ramamoorthi and "
      "Hanrahan 2001); E(n) / pi is what a light map stores";
  c["cosineLobe"] = {3.141593, 2.094395, 0.785398};
  c["interpolation"] =
      "trilinear over the grid cell around the point, invalid probes left out and the "
      "weights of the rest renormalized; nearest valid probe where none of the eight is "
      "valid, and for user points";
  return c;
}

[[noreturn]] void fail(const std::filesystem::path& path, const std::string& problem) {
  throw Error(fmt::format("{}: {}", path.string(), problem));
}

nlohmann::json parseFile(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) fail(path, "cannot open the file");
  std::ostringstream text;
  text << in.rdbuf();
  nlohmann::json j = nlohmann::json::parse(text.str(), nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) fail(path, "not valid JSON");
  return j;
}

glm::vec3 readPoint(const std::filesystem::path& path, const nlohmann::json& p,
                    const std::string& where) {
  if (!p.is_array() || p.size() != 3) fail(path, where + " is not an array [x, y, z]");
  glm::vec3 v;
  for (int a = 0; a < 3; ++a) {
    if (!p[a].is_number()) fail(path, where + " has a coordinate that is not a number");
    v[a] = p[a].get<float>();
    if (!std::isfinite(v[a])) fail(path, where + " has a coordinate that is not finite");
  }
  return v;
}

}  // namespace

std::string probesJson(const ProbeSet& set) {
  nlohmann::json j;
  j["format"] = "lightbake-probes";
  j["version"] = 1;
  j["convention"] = convention();
  j["placement"] = placementName(set.placement);
  if (set.counts.x > 0) {
    j["grid"] = {{"counts", {set.counts.x, set.counts.y, set.counts.z}},
                 {"origin", {set.origin.x, set.origin.y, set.origin.z}},
                 {"spacing", set.spacing},
                 {"order", "x fastest: index = i + nx (j + ny k)"}};
  }
  j["samples"] = set.samples;
  j["minDistance"] = set.minDistance;
  j["count"] = set.probes.size();
  j["invalid"] = set.invalid;
  nlohmann::json probes = nlohmann::json::array();
  for (const Probe& p : set.probes) {
    nlohmann::json q;
    q["position"] = {p.position.x, p.position.y, p.position.z};
    q["valid"] = p.valid;
    nlohmann::json sh = nlohmann::json::array();
    for (const glm::vec3& c : p.sh) sh.push_back({c.r, c.g, c.b});
    q["sh"] = sh;
    probes.push_back(q);
  }
  j["probes"] = probes;
  return j.dump(1) + "\n";
}

ProbeSet readProbesJson(const std::filesystem::path& path) {
  const nlohmann::json j = parseFile(path);
  if (!j.is_object() || j.value("format", "") != "lightbake-probes")
    fail(path, "not a lightbake probes file (\"format\": \"lightbake-probes\")");
  ProbeSet set;
  const std::string placement = j.value("placement", "points");
  set.placement = placement == "grid"   ? ProbePlacement::Grid
                  : placement == "auto" ? ProbePlacement::Auto
                                        : ProbePlacement::Points;
  if (j.contains("grid")) {
    const nlohmann::json& g = j["grid"];
    if (!g.contains("counts") || !g["counts"].is_array() || g["counts"].size() != 3 ||
        !g.contains("spacing") || !g["spacing"].is_number())
      fail(path, "\"grid\" needs \"counts\" [nx, ny, nz], \"origin\" and \"spacing\"");
    for (int a = 0; a < 3; ++a) set.counts[a] = g["counts"][a].get<int>();
    set.origin = readPoint(path, g.value("origin", nlohmann::json()), "grid.origin");
    set.spacing = g["spacing"].get<float>();
  }
  if (!j.contains("probes") || !j["probes"].is_array()) fail(path, "no \"probes\" array");
  for (std::size_t i = 0; i < j["probes"].size(); ++i) {
    const nlohmann::json& q = j["probes"][i];
    const std::string where = fmt::format("probes[{}]", i);
    if (!q.is_object() || !q.contains("sh") || !q["sh"].is_array() || q["sh"].size() != 9)
      fail(path, where + " needs \"position\", \"valid\" and 9 \"sh\" coefficients");
    Probe p;
    p.position = readPoint(path, q.value("position", nlohmann::json()), where + ".position");
    p.valid = q.value("valid", false);
    for (int k = 0; k < 9; ++k) p.sh[k] = readPoint(path, q["sh"][k], where + ".sh");
    set.invalid += p.valid ? 0 : 1;
    set.probes.push_back(p);
  }
  const long long expected = static_cast<long long>(set.counts.x) * set.counts.y * set.counts.z;
  if (set.counts.x > 0 && expected != static_cast<long long>(set.probes.size()))
    fail(path, fmt::format("the grid has {} x {} x {} probes but the file {}", set.counts.x,
                           set.counts.y, set.counts.z, set.probes.size()));
  return set;
}

std::vector<glm::vec3> readProbePoints(const std::filesystem::path& path) {
  const nlohmann::json j = parseFile(path);
  const nlohmann::json* points = &j;
  if (j.is_object()) {
    if (!j.contains("points")) fail(path, "no \"points\" array of [x, y, z]");
    points = &j["points"];
  }
  if (!points->is_array() || points->empty())
    fail(path, "expected a non-empty array of probe points [x, y, z]");
  std::vector<glm::vec3> out;
  for (std::size_t i = 0; i < points->size(); ++i)
    out.push_back(readPoint(path, (*points)[i], fmt::format("points[{}]", i)));
  return out;
}

}  // namespace lightbake
