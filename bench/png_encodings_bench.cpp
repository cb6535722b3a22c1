// The 8-bit light-map encodings (lightmap_encoding.h) against the float map they are made from:
// each scene is baked and cleaned in-process as `lightbake bake` does, then every page is
// quantized as the .glb's PNG would be (quantizeLightmap), decoded back (decodeLightmapTexel) and
// compared texel by texel with the float values (what lightmap_<k>.exr holds, before half
// rounding).
//
// Per lit texel (covered, valid, luminance above 1/1000 of the median valid texel's):
//   rel    |decoded - float| / |float| (RGB vectors, Euclidean): the error a viewer sees
//   chroma |decoded / L(decoded) - float / L(float)| (L: Rec. 709 luminance): the colour of a
//          dither dot; 0 where the error is grey
//   window rel of the 4 x 4 texel means around the texel: the error after the eye (or bilinear
//          lookups and mip-maps) average the dither; banding shows here
//   bilinear the value a GPU's bilinear lookup returns halfway between a texel and the one to its
//          right, against the mean of their float values: rgbm filters its codes before the
//          shader decodes them (RGB and M interpolated apart), srgb as an sRGB texture decodes
//          before filtering
// each at the 50th and 95th percentile, plus the share of lit texels at codes <= 10 in their
// largest channel (the symptom issue 13 names).
//
// Besides the library's encodings, two variants this bench quantizes itself, to choose from:
// srgb rounded to the nearest code (no dither), and srgb whose scale is the 99.9th percentile of
// the texels' largest channel (brighter texels clipped, keeping their hue).
//
// usage: png_encodings_bench [--cornell FILE] [--room-only] [--samples N]
// Defaults: examples/cornell_box.gltf at 128 texels per metre, 128 samples (scripts/demo's bake),
// and a generated room (4 x 3 x 4 m, a 1.2 m skylight in the ceiling under a sky of radiance 1,
// a 40 cd point light, a red box on the floor) at 24 texels per metre, 64 samples.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <string>
#include <vector>

#include <lightbake/lightbake.h>
#include <nlohmann/json.hpp>

using namespace lightbake;

namespace {

double luminance(const glm::dvec3& c) {
  return 0.2126 * c.r + 0.7152 * c.g + 0.0722 * c.b;
}

// ---------------------------------------------------------------------------------------------
// The generated room, written as a .gltf with its buffer in a data URI.

struct Mesh {
  std::vector<float> positions, normals;
  std::vector<std::uint32_t> indices;
};

// A quad from corner `o` along `u` and `v`, facing u x v.
void addQuad(Mesh& m, glm::vec3 o, glm::vec3 u, glm::vec3 v) {
  const glm::vec3 n = glm::normalize(glm::cross(u, v));
  const auto base = static_cast<std::uint32_t>(m.positions.size() / 3);
  for (const glm::vec3& p : {o, o + u, o + u + v, o + v}) {
    m.positions.insert(m.positions.end(), {p.x, p.y, p.z});
    m.normals.insert(m.normals.end(), {n.x, n.y, n.z});
  }
  m.indices.insert(m.indices.end(), {base, base + 1, base + 2, base, base + 2, base + 3});
}

Mesh roomWalls() {
  Mesh m;
  const float w = 2.0f, h = 3.0f, hole = 0.6f;
  addQuad(m, {-w, 0, w}, {2 * w, 0, 0}, {0, 0, -2 * w});  // floor, up
  addQuad(m, {-w, 0, -w}, {2 * w, 0, 0}, {0, h, 0});      // back wall, +z
  addQuad(m, {w, 0, w}, {-2 * w, 0, 0}, {0, h, 0});       // front wall, -z
  addQuad(m, {-w, 0, w}, {0, 0, -2 * w}, {0, h, 0});      // left wall, +x
  addQuad(m, {w, 0, -w}, {0, 0, 2 * w}, {0, h, 0});       // right wall, -x
  // The ceiling, facing down, round a square skylight.
  addQuad(m, {-w, h, -w}, {2 * w, 0, 0}, {0, 0, w - hole});
  addQuad(m, {-w, h, hole}, {2 * w, 0, 0}, {0, 0, w - hole});
  addQuad(m, {-w, h, -hole}, {w - hole, 0, 0}, {0, 0, 2 * hole});
  addQuad(m, {hole, h, -hole}, {w - hole, 0, 0}, {0, 0, 2 * hole});
  return m;
}

Mesh box(glm::vec3 lo, glm::vec3 hi) {
  Mesh m;
  const glm::vec3 d = hi - lo;
  addQuad(m, {lo.x, hi.y, hi.z}, {d.x, 0, 0}, {0, 0, -d.z});  // top
  addQuad(m, {lo.x, lo.y, hi.z}, {d.x, 0, 0}, {0, d.y, 0});   // +z
  addQuad(m, {hi.x, lo.y, lo.z}, {-d.x, 0, 0}, {0, d.y, 0});  // -z
  addQuad(m, {hi.x, lo.y, hi.z}, {0, 0, -d.z}, {0, d.y, 0});  // +x
  addQuad(m, {lo.x, lo.y, lo.z}, {0, 0, d.z}, {0, d.y, 0});   // -x
  return m;
}

std::string base64(const std::vector<std::uint8_t>& bytes) {
  static const char* k = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  for (std::size_t i = 0; i < bytes.size(); i += 3) {
    std::uint32_t v = static_cast<std::uint32_t>(bytes[i]) << 16;
    if (i + 1 < bytes.size()) v |= static_cast<std::uint32_t>(bytes[i + 1]) << 8;
    if (i + 2 < bytes.size()) v |= bytes[i + 2];
    out += k[(v >> 18) & 63];
    out += k[(v >> 12) & 63];
    out += i + 1 < bytes.size() ? k[(v >> 6) & 63] : '=';
    out += i + 2 < bytes.size() ? k[v & 63] : '=';
  }
  return out;
}

void writeRoom(const std::filesystem::path& path) {
  using nlohmann::json;
  json doc = {{"asset", {{"version", "2.0"}}}, {"scene", 0}};
  std::vector<std::uint8_t> bin;
  auto view = [&](const void* data, std::size_t bytes) {
    const std::size_t offset = bin.size();
    const auto* p = static_cast<const std::uint8_t*>(data);
    bin.insert(bin.end(), p, p + bytes);
    doc["bufferViews"].push_back({{"buffer", 0}, {"byteOffset", offset}, {"byteLength", bytes}});
    return doc["bufferViews"].size() - 1;
  };
  auto accessor = [&](std::size_t v, int type, std::size_t count, const char* shape) {
    doc["accessors"].push_back(
        {{"bufferView", v}, {"componentType", type}, {"count", count}, {"type", shape}});
    return doc["accessors"].size() - 1;
  };
  const std::vector<std::pair<Mesh, glm::vec3>> parts = {
      {roomWalls(), {0.7f, 0.7f, 0.68f}},
      {box({-1.4f, 0, 0.2f}, {-0.4f, 0.9f, 1.2f}), {0.7f, 0.15f, 0.1f}}};
  for (std::size_t k = 0; k < parts.size(); ++k) {
    const Mesh& m = parts[k].first;
    const std::size_t n = m.positions.size() / 3;
    const std::size_t p =
        accessor(view(m.positions.data(), m.positions.size() * 4), 5126, n, "VEC3");
    glm::vec3 lo(1e9f), hi(-1e9f);
    for (std::size_t i = 0; i < n; ++i)
      for (int c = 0; c < 3; ++c) {
        lo[c] = std::min(lo[c], m.positions[3 * i + c]);
        hi[c] = std::max(hi[c], m.positions[3 * i + c]);
      }
    doc["accessors"][p]["min"] = {lo.x, lo.y, lo.z};
    doc["accessors"][p]["max"] = {hi.x, hi.y, hi.z};
    const std::size_t nn = accessor(view(m.normals.data(), m.normals.size() * 4), 5126, n, "VEC3");
    const std::size_t ii =
        accessor(view(m.indices.data(), m.indices.size() * 4), 5125, m.indices.size(), "SCALAR");
    const glm::vec3 c = parts[k].second;
    doc["materials"].push_back(
        {{"pbrMetallicRoughness",
          {{"baseColorFactor", {c.r, c.g, c.b, 1.0}}, {"metallicFactor", 0.0}}}});
    doc["meshes"].push_back({{"primitives",
                              {{{"attributes", {{"POSITION", p}, {"NORMAL", nn}}},
                                {"indices", ii},
                                {"material", k}}}}});
    doc["nodes"].push_back({{"mesh", k}});
  }
  doc["extensionsUsed"] = {"KHR_lights_punctual"};
  doc["extensions"]["KHR_lights_punctual"]["lights"] = {
      {{"type", "point"}, {"color", {1.0, 0.85, 0.7}}, {"intensity", 40.0}}};
  doc["nodes"].push_back({{"translation", {1.0, 2.2, -1.0}},
                          {"extensions", {{"KHR_lights_punctual", {{"light", 0}}}}}});
  doc["scenes"] = {{{"nodes", {0, 1, 2}}}};
  doc["buffers"] = {
      {{"byteLength", bin.size()}, {"uri", "data:application/octet-stream;base64," + base64(bin)}}};
  std::ofstream(path) << doc.dump(1);
}

// ---------------------------------------------------------------------------------------------
// Encodings and their errors.

struct Page {
  int width, height;
  const std::vector<glm::vec3>* values;
  std::vector<char> lit;
};

// Every texel of a page decoded back from its 8-bit codes, and what a GPU's bilinear lookup
// halfway between texel i and the one to its right returns (`between`).
struct Decoded {
  std::vector<glm::vec3> texels, between;
};
using Decoder = std::function<Decoded(const Page&, int page)>;

// Halfway lookups of a texture whose texels decode before filtering (linear; srgb as an sRGB
// texture, which GPUs decode before they filter): the mean of the decoded pair.
std::vector<glm::vec3> meansToTheRight(const Page& p, const std::vector<glm::vec3>& texels) {
  std::vector<glm::vec3> out(texels.size(), glm::vec3(0.0f));
  for (std::size_t i = 0; i + 1 < texels.size(); ++i) out[i] = 0.5f * (texels[i] + texels[i + 1]);
  (void)p;
  return out;
}

Decoder library(PngEncoding encoding, const std::vector<Page>& pages) {
  std::vector<const std::vector<glm::vec3>*> values;
  for (const Page& p : pages) values.push_back(p.values);
  const LightmapEncoding e = chooseLightmapEncoding(encoding, values);
  return [e](const Page& p, int page) {
    const std::vector<std::uint8_t> bytes = quantizeLightmap(p.width, p.height, *p.values, e, page);
    const int channels = lightmapChannels(e);
    Decoded out;
    out.texels.resize(p.values->size());
    for (std::size_t i = 0; i < out.texels.size(); ++i) {
      std::array<std::uint8_t, 4> rgba{0, 0, 0, 255};
      std::memcpy(rgba.data(), &bytes[i * channels], static_cast<std::size_t>(channels));
      out.texels[i] = decodeLightmapTexel(e, rgba);
    }
    if (e.encoding != PngEncoding::Rgbm) {
      out.between = meansToTheRight(p, out.texels);
      return out;
    }
    // rgbm filters the codes (RGB and M each interpolated), then the shader decodes the mean.
    out.between.assign(out.texels.size(), glm::vec3(0.0f));
    for (std::size_t i = 0; i + 1 < out.texels.size(); ++i) {
      const double m = 0.5 * (bytes[i * 4 + 3] + bytes[i * 4 + 7]) / 255.0;
      for (int c = 0; c < 3; ++c)
        out.between[i][c] = static_cast<float>(0.5 * (bytes[i * 4 + c] + bytes[i * 4 + 4 + c]) /
                                               255.0 * m * e.rgbmRange * e.scale);
    }
    return out;
  };
}

double srgbEncode(double x) {
  return x <= 0.0031308 ? 12.92 * x : 1.055 * std::pow(x, 1.0 / 2.4) - 0.055;
}
double srgbDecode(double c) {
  return c <= 0.04045 ? c / 12.92 : std::pow((c + 0.055) / 1.055, 2.4);
}

// srgb rounded to the nearest code, scale the `percentile` of the lit texels' largest channel
// (1: the largest); a texel above it is scaled down whole, so it keeps its hue.
Decoder srgbVariant(const std::vector<Page>& pages, double percentile) {
  std::vector<float> largest;
  for (const Page& p : pages)
    for (std::size_t i = 0; i < p.values->size(); ++i)
      if (p.lit[i]) {
        const glm::vec3& v = (*p.values)[i];
        largest.push_back(std::max({v.r, v.g, v.b}));
      }
  std::sort(largest.begin(), largest.end());
  const double scale =
      largest.empty()
          ? 1.0
          : largest[std::min(largest.size() - 1, std::size_t(percentile * largest.size()))];
  return [scale](const Page& p, int) {
    Decoded d;
    std::vector<glm::vec3>& out = d.texels;
    out.resize(p.values->size());
    for (std::size_t i = 0; i < out.size(); ++i) {
      glm::dvec3 t = glm::dvec3((*p.values)[i]) / scale;
      const double top = std::max({t.r, t.g, t.b});
      if (top > 1.0) t /= top;
      for (int c = 0; c < 3; ++c) {
        const double code = std::round(srgbEncode(std::max(0.0, t[c])) * 255.0);
        out[i][c] = static_cast<float>(srgbDecode(code / 255.0) * scale);
      }
    }
    d.between = meansToTheRight(p, out);
    return d;
  };
}

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  const std::size_t k = std::min(v.size() - 1, static_cast<std::size_t>(q * v.size()));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

struct Row {
  double rel50, rel95, chroma95, window50, window95, between95;
};

Row measure(const std::vector<Page>& pages, const Decoder& decode) {
  std::vector<double> rel, chroma, window, between;
  for (std::size_t k = 0; k < pages.size(); ++k) {
    const Page& p = pages[k];
    const Decoded both = decode(p, static_cast<int>(k));
    const std::vector<glm::vec3>& decoded = both.texels;
    for (int y = 0; y < p.height; ++y)
      for (int x = 0; x < p.width; ++x) {
        const std::size_t i = static_cast<std::size_t>(y) * p.width + x;
        if (!p.lit[i]) continue;
        const glm::dvec3 f((*p.values)[i]), d(decoded[i]);
        rel.push_back(glm::length(d - f) / glm::length(f));
        const double ld = luminance(d);
        chroma.push_back(ld > 0 ? glm::length(d / ld - f / luminance(f)) : 1.0);
        // 4 x 4 window means over lit texels.
        glm::dvec3 sf(0.0), sd(0.0);
        for (int dy = -1; dy <= 2; ++dy)
          for (int dx = -1; dx <= 2; ++dx) {
            const int xx = x + dx, yy = y + dy;
            if (xx < 0 || yy < 0 || xx >= p.width || yy >= p.height) continue;
            const std::size_t j = static_cast<std::size_t>(yy) * p.width + xx;
            if (!p.lit[j]) continue;
            sf += glm::dvec3((*p.values)[j]);
            sd += glm::dvec3(decoded[j]);
          }
        window.push_back(glm::length(sd - sf) / glm::length(sf));
        if (x + 1 < p.width && p.lit[i + 1]) {
          const glm::dvec3 mean = 0.5 * (f + glm::dvec3((*p.values)[i + 1]));
          between.push_back(glm::length(glm::dvec3(both.between[i]) - mean) / glm::length(mean));
        }
      }
  }
  return {percentile(rel, 0.5),    percentile(rel, 0.95),    percentile(chroma, 0.95),
          percentile(window, 0.5), percentile(window, 0.95), percentile(between, 0.95)};
}

void runScene(const std::string& name, const std::filesystem::path& file, float texelsPerUnit,
              int samples, glm::vec3 sky) {
  const Scene scene = loadScene(file);
  UnwrapOptions uo;
  uo.texelsPerUnit = texelsPerUnit;
  const Atlas atlas = unwrapAndPack(scene, uo, PackOptions{});
  BakeOptions bo;
  bo.samples = samples;
  bo.skyRadiance = sky;
  BakeResult baked = bake(scene, atlas, bo);
  cleanLightmaps(scene, atlas, baked);

  std::vector<Page> pages;
  std::vector<double> valid;
  for (const LightmapPage& lp : baked.pages) {
    pages.push_back({lp.width, lp.height, &lp.irradianceOverPi, {}});
    for (std::size_t i = 0; i < lp.valid.size(); ++i)
      if (lp.valid[i]) valid.push_back(luminance(glm::dvec3(lp.irradianceOverPi[i])));
  }
  const double threshold = 1e-3 * percentile(valid, 0.5);
  std::size_t lit = 0, dark = 0;
  std::vector<const std::vector<glm::vec3>*> values;
  for (std::size_t k = 0; k < pages.size(); ++k) {
    const LightmapPage& lp = baked.pages[k];
    pages[k].lit.assign(lp.valid.size(), 0);
    for (std::size_t i = 0; i < lp.valid.size(); ++i)
      pages[k].lit[i] = lp.valid[i] && luminance(glm::dvec3(lp.irradianceOverPi[i])) > threshold;
    values.push_back(&lp.irradianceOverPi);
  }
  // Codes <= 10 in the linear encoding: the largest channel at most 10/255 of the scale.
  const float scale = lightmapScale(values);
  for (const Page& p : pages)
    for (std::size_t i = 0; i < p.lit.size(); ++i)
      if (p.lit[i]) {
        ++lit;
        const glm::vec3& v = (*p.values)[i];
        if (std::max({v.r, v.g, v.b}) / scale * 255.0f < 10.5f) ++dark;
      }
  std::printf("\n### %s: %zu pages, %zu lit texels, %.1f%% of them at linear codes <= 10\n\n",
              name.c_str(), pages.size(), lit, 100.0 * dark / std::max<std::size_t>(lit, 1));
  std::printf(
      "| encoding | rel p50 | rel p95 | chroma p95 | 4x4 mean rel p50 | 4x4 mean rel p95 | "
      "bilinear halfway rel p95 |\n");
  std::printf("|---|---|---|---|---|---|---|\n");
  const std::vector<std::pair<std::string, Decoder>> rows = {
      {"linear (dithered)", library(PngEncoding::Linear, pages)},
      {"srgb (dithered)", library(PngEncoding::Srgb, pages)},
      {"rgbm", library(PngEncoding::Rgbm, pages)},
      {"srgb, nearest code", srgbVariant(pages, 1.0)},
      {"srgb, nearest, scale p99.9", srgbVariant(pages, 0.999)},
  };
  for (const auto& [label, decode] : rows) {
    const Row r = measure(pages, decode);
    std::printf("| %s | %.2f%% | %.2f%% | %.2f%% | %.2f%% | %.2f%% | %.2f%% |\n", label.c_str(),
                100 * r.rel50, 100 * r.rel95, 100 * r.chroma95, 100 * r.window50, 100 * r.window95,
                100 * r.between95);
    std::fflush(stdout);
  }
}

}  // namespace

int main(int argc, char** argv) {
  std::filesystem::path cornell = "examples/cornell_box.gltf";
  bool roomOnly = false;
  int roomSamples = 64;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--cornell" && i + 1 < argc)
      cornell = argv[++i];
    else if (a == "--room-only")
      roomOnly = true;
    else if (a == "--samples" && i + 1 < argc)
      roomSamples = std::atoi(argv[++i]);
    else {
      std::fprintf(stderr,
                   "usage: png_encodings_bench [--cornell FILE] [--room-only] [--samples N]\n");
      return 2;
    }
  }
  try {
    if (!roomOnly) runScene("examples/cornell_box.gltf", cornell, 128.0f, 128, glm::vec3(0.0f));
    const std::filesystem::path room =
        std::filesystem::temp_directory_path() / "png_encodings_room.gltf";
    writeRoom(room);
    runScene("room (sky 1 through a skylight, 40 cd point light)", room, 24.0f, roomSamples,
             glm::vec3(1.0f));
    std::filesystem::remove(room);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "png_encodings_bench: %s\n", e.what());
    return 1;
  }
  return 0;
}
