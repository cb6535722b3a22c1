// The denoiser of indirect light (cleanLightmaps with only denoise on): it brings a low-sample
// bake much closer to a high-sample one, leaves direct light and its shadow edges alone, never
// mixes a floor with the wall standing on it, never mixes two charts nor uses invalid texels,
// and gives the same bytes for any thread count.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <iostream>
#include <random>

#include <tbb/global_control.h>

#include <lightbake/bake.h>
#include <lightbake/post.h>

#include "core/math.h"
#include "post/denoise_filter.h"
#include "test_scenes.h"

namespace lightbake::test {
namespace {

// A directional light travelling along `travel` (unit): the node rotation turning -Z onto it.
void addSun(GltfBuilder& b, double lux, glm::dvec3 travel) {
  const glm::dvec3 from(0.0, 0.0, -1.0);
  const glm::dvec3 axis = glm::cross(from, travel);
  const double s = glm::length(axis), c = glm::dot(from, travel);
  glm::dvec4 q(0.0, 0.0, 0.0, 1.0);  // x, y, z, w
  if (s > 1e-9) {
    const double angle = std::atan2(s, c);
    const glm::dvec3 a = axis / s * std::sin(angle / 2);
    q = glm::dvec4(a, std::cos(angle / 2));
  }
  addLight(b, {{"type", "directional"}, {"intensity", lux}}, {{"rotation", {q.x, q.y, q.z, q.w}}});
}

// Appends the quad a b c d (in order round its edge) to `mesh`, wound to face `facing`.
void addQuad(MeshData& mesh, glm::vec3 a, glm::vec3 b, glm::vec3 c, glm::vec3 d, glm::vec3 facing) {
  if (glm::dot(glm::cross(b - a, c - a), facing) < 0) std::swap(b, d);
  const auto first = static_cast<std::uint32_t>(mesh.positions.size());
  for (const glm::vec3& p : {a, b, c, d}) {
    mesh.positions.push_back(p);
    mesh.normals.push_back(glm::normalize(facing));
  }
  for (std::uint32_t k : {0u, 1u, 2u, 0u, 2u, 3u}) mesh.indices.push_back(first + k);
}

int greyMaterial(GltfBuilder& b, double albedo) {
  return b.addMaterial(
      {{"pbrMetallicRoughness",
        {{"baseColorFactor", {albedo, albedo, albedo, 1.0}}, {"metallicFactor", 0.0}}}});
}

// A 6 m x 6 m room, 3 m high, open at the top, walls facing in. A sun 45 degrees from straight
// down towards +X lights the wall at x = +3 and half the floor (the wall at x = -3 shades the
// rest): the shaded floor and the other walls get only bounced light.
Scene sunlitRoom() {
  GltfBuilder b;
  MeshData room;
  const float h = 3.0f;
  addQuad(room, {-3, 0, -3}, {3, 0, -3}, {3, 0, 3}, {-3, 0, 3}, {0, 1, 0});
  addQuad(room, {-3, 0, -3}, {-3, h, -3}, {-3, h, 3}, {-3, 0, 3}, {1, 0, 0});
  addQuad(room, {3, 0, -3}, {3, h, -3}, {3, h, 3}, {3, 0, 3}, {-1, 0, 0});
  addQuad(room, {-3, 0, -3}, {3, 0, -3}, {3, h, -3}, {-3, h, -3}, {0, 0, 1});
  addQuad(room, {-3, 0, 3}, {3, 0, 3}, {3, h, 3}, {-3, h, 3}, {0, 0, -1});
  room.material = greyMaterial(b, 0.7);
  b.addNode({{"mesh", b.addMesh({room})}});
  addSun(b, 1000.0, glm::normalize(glm::dvec3(1.0, -1.0, 0.0)));
  return loadBuilt(b, "denoise_room");
}

struct Unwrapped {
  Atlas atlas;
  std::vector<TexelSamples> samples;
};

Unwrapped unwrapAndPack(const Scene& scene, float texelsPerUnit) {
  UnwrapOptions uo;
  uo.texelsPerUnit = texelsPerUnit;
  Unwrapped u;
  u.atlas = pack(scene, unwrap(scene, uo), PackOptions{});
  u.samples = rasterizeTexels(scene, u.atlas);
  return u;
}

BakeResult bakeWith(const Scene& scene, const Atlas& atlas, int samples, int bounces,
                    std::uint64_t seed = 0) {
  BakeOptions options;
  options.samples = samples;
  options.bounces = bounces;
  options.seed = seed;
  return bake(scene, atlas, options);
}

PostOptions denoiseOnly() {
  PostOptions o;
  o.denoise = true;
  o.stitchSeams = false;
  o.dilate = false;
  return o;
}

// Root mean square difference of indirect light (all channels) over texels valid in `a`.
double indirectRmse(const BakeResult& a, const BakeResult& reference) {
  double sum = 0.0;
  std::size_t n = 0;
  for (std::size_t p = 0; p < a.pages.size(); ++p) {
    const LightmapPage& page = a.pages[p];
    for (std::size_t i = 0; i < page.covered.size(); ++i) {
      if (!page.covered[i] || page.backfaceFraction[i] > 0.1f) continue;
      const glm::vec3 d = page.sampledOverPi[i] - reference.pages[p].sampledOverPi[i];
      sum += glm::dot(d, d) / 3.0;
      ++n;
    }
  }
  return n ? std::sqrt(sum / static_cast<double>(n)) : 0.0;
}

TEST(Denoise, HalvesTheIndirectErrorOfALowSampleBake) {
  const Scene scene = sunlitRoom();
  const Unwrapped u = unwrapAndPack(scene, 6.0f);
  const BakeResult reference = bakeWith(scene, u.atlas, 256, 2, 1);
  BakeResult noisy = bakeWith(scene, u.atlas, 16, 2, 2);
  double mean = 0.0;
  std::size_t n = 0;
  for (const LightmapPage& page : reference.pages)
    for (std::size_t i = 0; i < page.covered.size(); ++i)
      if (page.covered[i]) mean += page.sampledOverPi[i].g, ++n;
  mean /= static_cast<double>(n);
  ASSERT_GT(mean, 1.0) << "the room should hold noticeable indirect light";

  const double before = indirectRmse(noisy, reference);
  cleanLightmaps(scene, u.atlas, noisy, denoiseOnly());
  const double after = indirectRmse(noisy, reference);
  std::cout << "[ measured ] indirect RMSE at 16 spp against 256 spp (mean indirect " << mean
            << "): raw " << before << ", denoised " << after << ", ratio " << before / after
            << "\n";
  EXPECT_GE(before / after, 2.0);
}

// The indirect light summed over each region of valid texels, per page: each chart, and each
// chart's quarters (split at the median of its texels' page x and y). Uniform texel density makes
// a texel count stand for area.
std::vector<double> regionSums(const BakeResult& r, const Atlas& atlas,
                               const std::vector<TexelSamples>& samples) {
  std::vector<double> sums;
  for (std::size_t p = 0; p < r.pages.size(); ++p) {
    const LightmapPage& page = r.pages[p];
    const TexelSamples& s = samples[p];
    std::vector<std::vector<std::size_t>> texelsOfChart;
    for (std::size_t i = 0; i < page.valid.size(); ++i) {
      if (!page.valid[i] || s.triangle[i] < 0) continue;
      const int chart = atlas.charts.chartOfTriangle[static_cast<std::size_t>(s.triangle[i])];
      if (static_cast<std::size_t>(chart) >= texelsOfChart.size()) texelsOfChart.resize(chart + 1);
      texelsOfChart[static_cast<std::size_t>(chart)].push_back(i);
    }
    for (const std::vector<std::size_t>& texels : texelsOfChart) {
      if (texels.size() < 64) continue;
      std::vector<int> xs, ys;
      for (std::size_t i : texels) {
        xs.push_back(static_cast<int>(i % static_cast<std::size_t>(s.width)));
        ys.push_back(static_cast<int>(i / static_cast<std::size_t>(s.width)));
      }
      std::vector<int> sx = xs, sy = ys;
      std::nth_element(sx.begin(), sx.begin() + sx.size() / 2, sx.end());
      std::nth_element(sy.begin(), sy.begin() + sy.size() / 2, sy.end());
      const int mx = sx[sx.size() / 2], my = sy[sy.size() / 2];
      double whole = 0.0, quarter[4] = {0, 0, 0, 0};
      for (std::size_t k = 0; k < texels.size(); ++k) {
        const double v = luminance(page.sampledOverPi[texels[k]]);
        whole += v;
        quarter[(xs[k] < mx ? 0 : 1) + (ys[k] < my ? 0 : 2)] += v;
      }
      sums.push_back(whole);
      for (double q : quarter) sums.push_back(q);
    }
  }
  return sums;
}

// The filter moves noise around but keeps each chart's mean (its edge-stopping alone would
// darken: a bright outlier differs most from its neighbours and is weighted least; 2.7% over
// the room at 4 samples, 0.9% at 16, before the residual went back).
TEST(Denoise, KeepsEveryRegionsMean) {
  const Scene scene = sunlitRoom();
  const Unwrapped u = unwrapAndPack(scene, 6.0f);
  for (int samples : {4, 16}) {
    BakeResult noisy = bakeWith(scene, u.atlas, samples, 2, 3);
    BakeResult denoised = noisy;
    cleanLightmaps(scene, u.atlas, denoised, denoiseOnly());
    // Validity as the clean-up judged it, for both.
    for (std::size_t p = 0; p < noisy.pages.size(); ++p)
      noisy.pages[p].valid = denoised.pages[p].valid;
    const std::vector<double> before = regionSums(noisy, u.atlas, u.samples);
    const std::vector<double> after = regionSums(denoised, u.atlas, u.samples);
    ASSERT_EQ(before.size(), after.size());
    ASSERT_GE(before.size(), 25u);  // 5 walls, each whole and in quarters
    // Entries come as a chart, then its four quarters.
    double worstChart = 0.0, worstQuarter = 0.0, total = 0.0, totalAfter = 0.0;
    for (std::size_t k = 0; k < before.size(); ++k) {
      if (before[k] <= 0.0) continue;
      const double off = std::abs(after[k] / before[k] - 1.0);
      if (k % 5 == 0) {
        worstChart = std::max(worstChart, off);
        total += before[k];
        totalAfter += after[k];
      } else {
        worstQuarter = std::max(worstQuarter, off);
      }
    }
    std::cout << "[ measured ] " << samples << " spp: denoised / raw indirect, whole room "
              << totalAfter / total << "; worst chart off by " << worstChart
              << ", worst chart quarter by " << worstQuarter
              << " (light the filter smoothed across the quarters' borders too)\n";
    EXPECT_LE(std::abs(totalAfter / total - 1.0), 5e-4);
    EXPECT_LE(worstChart, 5e-4);
  }
}

// A 2 m cube standing on a 20 m floor, a sun 30 degrees off vertical towards +X: the shadow's
// far edge is the line x = 1 + 2 tan 30. Denoising moves neither it nor the direct light.
TEST(Denoise, KeepsTheContactShadowEdge) {
  GltfBuilder b;
  MeshData floor = gridPlane(10, 10, 2.0f);
  for (glm::vec3& p : floor.positions) p -= glm::vec3(10.0f, 0.0f, 10.0f);
  floor.material = greyMaterial(b, 0.7);
  b.addNode({{"mesh", b.addMesh({floor})}});
  b.addNode(
      {{"mesh", b.addMesh({makeCube(1.0f, glm::vec3(0.0f, 1.0f, 0.0f), greyMaterial(b, 0.8))})}});
  const double tilt = 30.0 * kPi / 180.0;
  addSun(b, 1000.0, glm::dvec3(std::sin(tilt), -std::cos(tilt), 0.0));
  const Scene scene = loadBuilt(b, "denoise_contact");
  const float density = 8.0f, texel = 1.0f / density;
  const Unwrapped u = unwrapAndPack(scene, density);
  const BakeResult raw = bakeWith(scene, u.atlas, 16, 1);
  BakeResult denoised = raw;
  cleanLightmaps(scene, u.atlas, denoised, denoiseOnly());

  const double edge = 1.0 + 2.0 * std::tan(tilt);
  const double full = 1000.0 * std::cos(tilt) / kPi;
  // Floor texels near z = 0 behind the cube, ordered by x: where the total first exceeds half
  // the full sun is the edge as the light map shows it.
  struct Texel {
    float x;
    std::size_t page, index;
  };
  std::vector<Texel> line;
  int directChecked = 0;
  for (std::size_t p = 0; p < u.samples.size(); ++p) {
    const TexelSamples& s = u.samples[p];
    for (std::size_t i = 0; i < s.triangle.size(); ++i) {
      // Texels inside geometry are refilled from their neighbours, exact part and all.
      if (s.triangle[i] < 0 || !raw.pages[p].covered[i] || !denoised.pages[p].valid[i]) continue;
      const LightmapPage& before = raw.pages[p];
      const LightmapPage& after = denoised.pages[p];
      const glm::vec3 directBefore = before.irradianceOverPi[i] - before.sampledOverPi[i];
      const glm::vec3 directAfter = after.irradianceOverPi[i] - after.sampledOverPi[i];
      EXPECT_NEAR(directAfter.r, directBefore.r, 1e-4f * (directBefore.r + 1.0f));
      ++directChecked;
      const glm::vec3 x = s.position[i];
      if (s.geometricNormal[i].y > 0.99f && std::abs(x.y) < 1e-4f && std::abs(x.z) < 0.5f &&
          x.x > 1.2f && x.x < 3.5f)
        line.push_back({x.x, p, i});
    }
  }
  EXPECT_GT(directChecked, 20000);
  ASSERT_GT(line.size(), 50u);
  std::sort(line.begin(), line.end(), [](const Texel& a, const Texel& c) {
    return a.x < c.x || (a.x == c.x && a.index < c.index);
  });
  auto edgeOf = [&](const BakeResult& r, float z) {
    // The texels of one row (z within half a texel), first one lit.
    for (const Texel& t : line) {
      const glm::vec3 at = u.samples[t.page].position[t.index];
      if (std::abs(at.z - z) > 0.5f * texel) continue;
      if (r.pages[t.page].irradianceOverPi[t.index].r > 0.5 * full) return static_cast<double>(t.x);
    }
    return -1.0;
  };
  for (float z : {-0.3f, 0.0f, 0.3f}) {
    const double rawEdge = edgeOf(raw, z), denoisedEdge = edgeOf(denoised, z);
    EXPECT_NEAR(rawEdge, edge, texel) << "row z = " << z;
    EXPECT_NEAR(denoisedEdge, edge, texel) << "row z = " << z;
    EXPECT_NEAR(denoisedEdge, rawEdge, texel) << "row z = " << z;
  }
}

// A floor and the wall standing on it in ONE chart (unfolded along their shared edge), so that
// only the crease keeps them apart. A sun travelling horizontally lights the wall and not the
// floor: with one bounce the wall's indirect light is exactly 0 (the floor sends nothing) and
// the floor next to it gets much light from the wall.
struct Crease {
  Scene scene;
  Atlas atlas;
};
Crease floorAndWallInOneChart(float density) {
  GltfBuilder b;
  MeshData mesh;
  addQuad(mesh, {-4, 0, -4}, {4, 0, -4}, {4, 0, 4}, {-4, 0, 4}, {0, 1, 0});
  addQuad(mesh, {-4, 0, -4}, {4, 0, -4}, {4, 3, -4}, {-4, 3, -4}, {0, 0, 1});
  mesh.material = greyMaterial(b, 0.8);
  b.addNode({{"mesh", b.addMesh({mesh})}});
  addSun(b, 1000.0, glm::dvec3(0.0, 0.0, -1.0));
  Crease c;
  c.scene = loadBuilt(b, "denoise_crease");
  Charts charts;
  charts.mode = UnwrapMode::Charts;
  charts.chartOfTriangle.assign(c.scene.triangles.size(), 0);
  Chart chart;
  chart.instance = 0;
  for (std::uint32_t t = 0; t < c.scene.triangles.size(); ++t) {
    chart.triangles.push_back(t);
    for (int k = 0; k < 3; ++k) {
      // The floor (y = 0) maps by (x, z), the wall (z = -4) by (x, -y): one formula, which agrees
      // along the shared edge.
      const glm::vec3 p = c.scene.positions[c.scene.triangles[t][k]];
      chart.uvs.push_back(glm::vec2(p.x + 4.0f, p.z + 4.0f - p.y + 3.0f) * density);
    }
  }
  charts.charts.push_back(chart);
  c.atlas = pack(c.scene, std::move(charts), PackOptions{});
  return c;
}

TEST(Denoise, NeverMixesAcrossACrease) {
  const float density = 8.0f;
  const Crease c = floorAndWallInOneChart(density);
  ASSERT_EQ(c.atlas.charts.charts.size(), 1u) << "the test needs floor and wall in one chart";
  const BakeResult reference = bakeWith(c.scene, c.atlas, 256, 1, 1);
  const BakeResult raw = bakeWith(c.scene, c.atlas, 16, 1, 2);
  BakeResult denoised = raw;
  cleanLightmaps(c.scene, c.atlas, denoised, denoiseOnly());
  // The same filter with every guard off (a plain blur) mixes them: the check below sees that.
  BakeResult mixed = raw;
  {
    std::vector<post::PageView> views(mixed.pages.size());
    const std::vector<TexelSamples>& samples = mixed.samples;
    for (std::size_t p = 0; p < views.size(); ++p) {
      views[p].page = &mixed.pages[p];
      views[p].samples = &mixed.samples[p];
      views[p].chart.assign(samples[p].triangle.size(), -1);
      views[p].valid.assign(samples[p].triangle.size(), 0);
      for (std::size_t i = 0; i < samples[p].triangle.size(); ++i)
        if (samples[p].triangle[i] >= 0) views[p].chart[i] = 0, views[p].valid[i] = 1;
    }
    post::DenoiseSettings unguarded;
    unguarded.creaseCosine = -2.0f;
    unguarded.normalPower = 0.0f;
    unguarded.planeSigma = 1e6f;
    unguarded.luminanceSigma = 1e6f;
    post::denoiseIndirect(views, c.atlas, unguarded);
  }

  const float texel = 1.0f / density;
  int wallTexels = 0;
  double nearReference = 0.0, nearDenoised = 0.0, nearRaw = 0.0, nearMixed = 0.0;
  int nearTexels = 0;
  for (std::size_t p = 0; p < raw.samples.size(); ++p) {
    const TexelSamples& s = raw.samples[p];
    for (std::size_t i = 0; i < s.triangle.size(); ++i) {
      if (s.triangle[i] < 0) continue;
      if (s.geometricNormal[i].z > 0.99f) {
        ASSERT_EQ(raw.pages[p].sampledOverPi[i], glm::vec3(0.0f));
        EXPECT_EQ(denoised.pages[p].sampledOverPi[i], glm::vec3(0.0f))
            << "floor light leaked onto the wall at y = " << s.position[i].y;
        ++wallTexels;
      } else if (s.position[i].z < -4.0f + 2.0f * texel && std::abs(s.position[i].x) < 3.0f) {
        nearReference += reference.pages[p].sampledOverPi[i].r;
        nearDenoised += denoised.pages[p].sampledOverPi[i].r;
        nearRaw += raw.pages[p].sampledOverPi[i].r;
        nearMixed += mixed.pages[p].sampledOverPi[i].r;
        ++nearTexels;
      }
    }
  }
  EXPECT_GT(wallTexels, 1000);
  ASSERT_GT(nearTexels, 50);
  std::cout << "[ measured ] floor within 2 texels of the wall, mean indirect: reference "
            << nearReference / nearTexels << ", raw " << nearRaw / nearTexels << ", denoised "
            << nearDenoised / nearTexels << ", unguarded blur " << nearMixed / nearTexels << "\n";
  // The raw 16-sample mean over these texels is within about 2% of the reference; the filter may
  // add a little bias from the floor further out (less lit), far less than the wall's 0 would.
  EXPECT_NEAR(nearDenoised / nearReference, 1.0, 0.08);
  EXPECT_LT(nearMixed / nearReference, 0.85) << "the check should see a filter that mixes them";
}

// Synthetic page: two charts side by side on one plane (the boundary is invisible to position and
// normal), indirect levels 1 and 10 with noise, invalid texels holding huge values and one NaN.
// Every filtered valid texel must stay within the range of its own chart's valid finite inputs;
// invalid ones and the NaN one are left to the refill.
TEST(Denoise, NeverMixesChartsNorUsesInvalidTexels) {
  const int w = 48, h = 24;
  const float texel = 0.1f;
  LightmapPage page;
  TexelSamples samples;
  page.width = samples.width = w;
  page.height = samples.height = h;
  const std::size_t n = static_cast<std::size_t>(w) * h;
  post::PageView view;
  view.chart.resize(n);
  view.valid.resize(n);
  std::mt19937 random(7);
  float lowest[2] = {1e30f, 1e30f}, highest[2] = {-1e30f, -1e30f};
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const std::size_t i = static_cast<std::size_t>(y) * w + x;
      const int chart = x < w / 2 ? 0 : 1;
      samples.triangle.push_back(chart);
      samples.position.emplace_back(x * texel, 0.0f, y * texel);
      samples.normal.emplace_back(0.0f, 1.0f, 0.0f);
      samples.geometricNormal.emplace_back(0.0f, 1.0f, 0.0f);
      const bool valid = (x * 7 + y * 3) % 11 != 0;
      const float level = chart == 0 ? 1.0f : 10.0f;
      const float noise = static_cast<float>(random() % 1000) / 1000.0f - 0.5f;
      float value = valid ? level * (1.0f + noise) : 1e6f;
      const bool broken = x == 3 * w / 4 && y == h / 2;  // a valid texel whose light is NaN
      if (broken) value = std::nanf("");
      page.sampledOverPi.emplace_back(value);
      page.irradianceOverPi.emplace_back(value + 3.0f);  // direct part 3 (NaN for the broken)
      view.chart[i] = chart;
      view.valid[i] = valid ? 1 : 0;
      if (valid && !broken) {
        lowest[chart] = std::min(lowest[chart], value);
        highest[chart] = std::max(highest[chart], value);
      }
    }
  page.covered.assign(n, 1);
  view.page = &page;
  view.samples = &samples;
  std::vector<post::PageView> views{view};
  const std::vector<glm::vec3> before = page.sampledOverPi;
  post::denoiseIndirect(views, Atlas{});
  double spreadBefore = 0.0, spreadAfter = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    const int chart = view.chart[i];
    const float v = page.sampledOverPi[i].r;
    const bool broken = std::isnan(before[i].r);
    if (!view.valid[i] || broken) {
      // Left for the refill, which runs after the denoiser.
      EXPECT_TRUE(v == before[i].r || (broken && std::isnan(v))) << "texel " << i;
      continue;
    }
    // Valid texels take only valid, finite light of their own chart.
    EXPECT_GE(v, lowest[chart]) << "texel " << i;
    EXPECT_LE(v, highest[chart]) << "texel " << i;
    EXPECT_NEAR(page.irradianceOverPi[i].r - v, 3.0f, 1e-3f);
    if (view.valid[i] && chart == 0) {
      spreadBefore += std::abs(before[i].r - 1.0f);
      spreadAfter += std::abs(v - 1.0f);
    }
  }
  EXPECT_LT(spreadAfter, 0.25 * spreadBefore) << "the noise should have gone";
}

TEST(Denoise, SameBytesForAnyThreadCount) {
  const Scene scene = sunlitRoom();
  const Unwrapped u = unwrapAndPack(scene, 6.0f);
  const BakeResult noisy = bakeWith(scene, u.atlas, 8, 1);
  BakeResult one = noisy, two = noisy;
  {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, 1);
    cleanLightmaps(scene, u.atlas, one, denoiseOnly());
  }
  {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, 2);
    cleanLightmaps(scene, u.atlas, two, denoiseOnly());
  }
  ASSERT_EQ(one.pages.size(), two.pages.size());
  bool changed = false;
  for (std::size_t p = 0; p < one.pages.size(); ++p) {
    for (auto field : {&LightmapPage::irradianceOverPi, &LightmapPage::sampledOverPi}) {
      const std::vector<glm::vec3>& a = one.pages[p].*field;
      const std::vector<glm::vec3>& c = two.pages[p].*field;
      ASSERT_EQ(a.size(), c.size());
      EXPECT_EQ(std::memcmp(a.data(), c.data(), a.size() * sizeof(glm::vec3)), 0);
      changed = changed || std::memcmp(a.data(), (noisy.pages[p].*field).data(),
                                       a.size() * sizeof(glm::vec3)) != 0;
    }
  }
  EXPECT_TRUE(changed) << "the filter should have changed something";
}

}  // namespace
}  // namespace lightbake::test
