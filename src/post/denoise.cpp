// Denoising indirect light: an edge-avoiding a-trous filter over each page's texel grid, guided
// by world position, normal and chart. It follows:
// - Dammertz, Sewtz, Hanika and Lensch, "Edge-Avoiding A-Trous Wavelet Transform for fast Global
//   Illumination Filtering", HPG 2010: the B3-spline kernel spread 2^i texels apart, edge-stopping
//   weights on position and normal;
// - Schied et al., "Spatiotemporal Variance-Guided Filtering", HPG 2017: the luminance
//   edge-stopping scaled by the local noise deviation (estimated here in space, from the page);
// and, in place of the kernel's weighted mean, a weighted least-squares plane through its taps
// (fitAtCentre), so that a kernel on one side of a slope is not biased.
//
// Why this shape: indirect light in a light map is smooth over surfaces but Monte Carlo noisy,
// and its real edges sit where geometry changes (creases, chart borders, contact). Seams split
// charts, so within one chart the page grid is the surface's own parameterisation and a grid
// filter is a surface filter. Direct light is left alone, so shadows stay as sharp as baked.
//
// Each texel's result depends only on the previous iteration's buffers, read in a fixed order,
// so the bytes are the same for any thread count.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "core/math.h"
#include "denoise_filter.h"

namespace lightbake::post {

namespace {

// The B3-spline taps of a-trous wavelets: the 5 x 5 kernel is their outer product.
constexpr std::array<float, 5> kSpline = {1.0f / 16, 1.0f / 4, 3.0f / 8, 1.0f / 4, 1.0f / 16};
// Shading normals this close count as one (normal weight 1, no pow): the texels of a flat chart.
constexpr float kSameNormalCos = 0.99999f;
// The luminance edge-stopping's floor (PageGuide::luminanceFloor): this fraction of the page's
// mean indirect luminance, and at least kMinLuminanceFloor (a page black everywhere).
constexpr float kLuminanceFloorFraction = 1e-4f;
constexpr float kMinLuminanceFloor = 1e-30f;

// What the filter reads about one page, and never changes.
struct PageGuide {
  int width = 0, height = 0;
  const std::int32_t* chart = nullptr;
  const std::int32_t* region = nullptr;  // texels in sight of each other (PageView::region)
  // 1 where the texel may feed others: valid (covered, not inside geometry) and finite.
  const std::uint8_t* feeds = nullptr;
  const glm::vec3* position = nullptr;
  const glm::vec3* normal = nullptr;
  const glm::vec3* geometricNormal = nullptr;
  // World size of one texel of the texel's chart (0 where the chart has no two valid texels side
  // by side): distances are judged relative to it, so the filter works the same at any density.
  std::vector<float> texelSize;
  // Below this the luminance edge-stopping treats two values as equal: keeps the weights finite
  // where no noise is left (an unlit region is exactly 0 everywhere).
  float luminanceFloor = 0.0f;

  std::size_t index(int x, int y) const {
    return static_cast<std::size_t>(y) * static_cast<std::size_t>(width) +
           static_cast<std::size_t>(x);
  }
  bool usable(int x, int y) const {
    return x >= 0 && y >= 0 && x < width && y < height && feeds[index(x, y)] != 0 &&
           chart[index(x, y)] >= 0;
  }
};

// The median distance between valid texels of a chart that sit side by side on the page. The
// median ignores texels at chart borders, whose points are clamped onto their triangle.
void measureTexelSizes(PageGuide& guide) {
  std::vector<std::vector<float>> distancesOfChart;
  auto record = [&](std::size_t a, std::size_t b) {
    if (guide.chart[a] != guide.chart[b]) return;
    const auto c = static_cast<std::size_t>(guide.chart[a]);
    if (c >= distancesOfChart.size()) distancesOfChart.resize(c + 1);
    distancesOfChart[c].push_back(glm::length(guide.position[a] - guide.position[b]));
  };
  for (int y = 0; y < guide.height; ++y)
    for (int x = 0; x < guide.width; ++x) {
      if (!guide.usable(x, y)) continue;
      if (guide.usable(x + 1, y)) record(guide.index(x, y), guide.index(x + 1, y));
      if (guide.usable(x, y + 1)) record(guide.index(x, y), guide.index(x, y + 1));
    }
  std::vector<float> sizeOfChart(distancesOfChart.size(), 0.0f);
  for (std::size_t c = 0; c < distancesOfChart.size(); ++c) {
    std::vector<float>& d = distancesOfChart[c];
    if (d.empty()) continue;
    std::nth_element(d.begin(), d.begin() + static_cast<std::ptrdiff_t>(d.size() / 2), d.end());
    sizeOfChart[c] = d[d.size() / 2];
  }
  guide.texelSize.assign(static_cast<std::size_t>(guide.width) * guide.height, 0.0f);
  for (std::size_t i = 0; i < guide.texelSize.size(); ++i)
    if (guide.feeds[i] && guide.chart[i] >= 0 &&
        static_cast<std::size_t>(guide.chart[i]) < sizeOfChart.size())
      guide.texelSize[i] = sizeOfChart[static_cast<std::size_t>(guide.chart[i])];
}

// Whether texel q may ever feed texel p as far as geometry goes: one region (same chart, no
// wall between them), no crease between them (whether q feeds at all is the caller's check).
bool sameSurface(const PageGuide& guide, std::size_t p, std::size_t q, float creaseCosine) {
  return guide.region[p] == guide.region[q] &&
         glm::dot(guide.normal[p], guide.normal[q]) >= creaseCosine &&
         glm::dot(guide.geometricNormal[p], guide.geometricNormal[q]) >= creaseCosine;
}

template <typename RowFunction>
void forEachRow(int height, RowFunction row) {
  tbb::parallel_for(tbb::blocked_range<int>(0, height), [&](const tbb::blocked_range<int>& rows) {
    for (int y = rows.begin(); y != rows.end(); ++y) row(y);
  });
}

// The variance of the noise in each texel's indirect luminance, estimated from the page alone
// (the bake keeps no per-texel variance). The residual against the mean of the 4 neighbours
// cancels smooth (linear) variation and keeps the noise: for independent noise of variance s^2
// and k neighbours, E[r^2] = s^2 (1 + 1/k). Those estimates are averaged over a 5 x 5 window.
std::vector<float> estimateNoiseVariance(const PageGuide& guide,
                                         const std::vector<float>& luminanceOf,
                                         float creaseCosine) {
  const std::size_t n = luminanceOf.size();
  std::vector<float> single(n, -1.0f);  // -1: no neighbour to compare with
  forEachRow(guide.height, [&](int y) {
    for (int x = 0; x < guide.width; ++x) {
      const std::size_t p = guide.index(x, y);
      if (!guide.feeds[p]) continue;
      constexpr int kDx[4] = {1, -1, 0, 0}, kDy[4] = {0, 0, 1, -1};
      float sum = 0.0f;
      int k = 0;
      for (int d = 0; d < 4; ++d) {
        if (!guide.usable(x + kDx[d], y + kDy[d])) continue;
        const std::size_t q = guide.index(x + kDx[d], y + kDy[d]);
        if (!sameSurface(guide, p, q, creaseCosine)) continue;
        sum += luminanceOf[q];
        ++k;
      }
      if (k == 0) continue;
      const float r = luminanceOf[p] - sum / static_cast<float>(k);
      single[p] = r * r * static_cast<float>(k) / static_cast<float>(k + 1);
    }
  });
  std::vector<float> variance(n, 0.0f);
  forEachRow(guide.height, [&](int y) {
    for (int x = 0; x < guide.width; ++x) {
      const std::size_t p = guide.index(x, y);
      if (!guide.feeds[p]) continue;
      float sum = 0.0f;
      int count = 0;
      for (int dy = -2; dy <= 2; ++dy)
        for (int dx = -2; dx <= 2; ++dx) {
          if (!guide.usable(x + dx, y + dy)) continue;
          const std::size_t q = guide.index(x + dx, y + dy);
          if (single[q] < 0.0f || !sameSurface(guide, p, q, creaseCosine)) continue;
          sum += single[q];
          ++count;
        }
      variance[p] = count > 0 ? sum / static_cast<float>(count) : 0.0f;
    }
  });
  return variance;
}

// The weight of tap q for texel p apart from the spline and luminance: normal similarity and
// how well q's point lies on p's surface (0 when q must not feed p at all).
float geometryWeight(const PageGuide& guide, std::size_t p, std::size_t q, float gridDistance,
                     int step, const DenoiseSettings& settings) {
  if (!sameSurface(guide, p, q, settings.creaseCosine)) return 0.0f;
  const float h = guide.texelSize[p];
  const glm::vec3 d = guide.position[q] - guide.position[p];
  // Neighbours on the grid are neighbours on the surface within a chart; a point much further
  // away than its place on the grid says is somewhere else (a fold, a sliver's clamped sample).
  const float distance = glm::length(d);
  if (distance > 2.0f * gridDistance * h + 2.0f * h) return 0.0f;
  const float offPlane = std::max(std::abs(glm::dot(guide.geometricNormal[p], d)),
                                  std::abs(glm::dot(guide.geometricNormal[q], d)));
  const float planeScale = settings.planeSigma * h * static_cast<float>(step);
  // Flat charts (most of them) skip the transcendental functions.
  const float plane =
      offPlane > 0.0f ? std::exp(-0.5f * offPlane * offPlane / (planeScale * planeScale)) : 1.0f;
  const float cosine = glm::dot(guide.normal[p], guide.normal[q]);
  return cosine >= kSameNormalCos ? plane : plane * std::pow(cosine, settings.normalPower);
}

// One tap of the kernel: the texel, its weight and its offset in taps.
struct Tap {
  std::size_t index;
  float weight, dx, dy;
};

// The value at the kernel's centre from its taps: their weighted mean, or with `linearFit` a
// weighted least-squares plane through them evaluated at the centre. A mean is biased wherever
// the taps lie mostly on one side and the light has a slope: along chart borders and creases,
// exactly where indirect light changes fastest (beside a wall), and where edge-stopping dropped
// one side. The plane is exact for linear light there, and is the mean where the taps are
// balanced. Written as weights alpha_q (summing to 1) so that the variance follows as
// sum alpha_q^2 var_q. The result is kept within the taps' range so that extrapolating from a
// noisy slope never makes light (or negative light) that no tap has.
void fitAtCentre(const Tap* taps, int count, bool linearFit, float ridge,
                 const std::vector<glm::vec3>& colour, const std::vector<float>& variance,
                 glm::vec3& colourOut, float& varianceOut) {
  float weightSum = 0.0f, meanX = 0.0f, meanY = 0.0f;
  for (int k = 0; k < count; ++k) {
    weightSum += taps[k].weight;
    meanX += taps[k].weight * taps[k].dx;
    meanY += taps[k].weight * taps[k].dy;
  }
  meanX /= weightSum;
  meanY /= weightSum;
  // The centre seen from the taps' weighted centroid, through the inverse of their (ridged)
  // weighted covariance: alpha_q = w_q / W (1 + (d_q - mean) . g). The ridge keeps a row of taps
  // (a chart one texel wide) from giving a singular covariance; the full kernel's covariance is
  // 1 on each axis.
  float gx = 0.0f, gy = 0.0f;
  if (linearFit) {
    float sxx = ridge, sxy = 0.0f, syy = ridge;
    for (int k = 0; k < count; ++k) {
      const float ex = taps[k].dx - meanX, ey = taps[k].dy - meanY, w = taps[k].weight / weightSum;
      sxx += w * ex * ex;
      sxy += w * ex * ey;
      syy += w * ey * ey;
    }
    const float det = sxx * syy - sxy * sxy;
    gx = -(syy * meanX - sxy * meanY) / det;
    gy = -(sxx * meanY - sxy * meanX) / det;
  }
  glm::vec3 sum(0.0f), lowest(std::numeric_limits<float>::max()),
      highest(-std::numeric_limits<float>::max());
  float varianceSum = 0.0f;
  for (int k = 0; k < count; ++k) {
    const Tap& t = taps[k];
    const float alpha = t.weight / weightSum * (1.0f + (t.dx - meanX) * gx + (t.dy - meanY) * gy);
    const glm::vec3& c = colour[t.index];
    sum += alpha * c;
    varianceSum += alpha * alpha * variance[t.index];
    lowest = glm::min(lowest, c);
    highest = glm::max(highest, c);
  }
  colourOut = glm::clamp(sum, lowest, highest);
  varianceOut = varianceSum;
}

// One a-trous iteration at tap spacing `step`: colour and variance in, colour and variance out.
void filterOnce(const PageGuide& guide, int step, const DenoiseSettings& settings,
                const std::vector<glm::vec3>& colourIn, const std::vector<float>& varianceIn,
                std::vector<glm::vec3>& colourOut, std::vector<float>& varianceOut) {
  forEachRow(guide.height, [&](int y) {
    for (int x = 0; x < guide.width; ++x) {
      const std::size_t p = guide.index(x, y);
      colourOut[p] = colourIn[p];
      varianceOut[p] = varianceIn[p];
      if (!guide.feeds[p] || !(guide.texelSize[p] > 0.0f)) continue;
      // The edge-stopping scale from the variance blurred over the 3 x 3 neighbours (as SVGF
      // does): a single texel's estimate is itself noisy.
      float blurred = 0.0f, blurWeight = 0.0f;
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          if (!guide.usable(x + dx, y + dy)) continue;
          const std::size_t q = guide.index(x + dx, y + dy);
          if (!sameSurface(guide, p, q, settings.creaseCosine)) continue;
          const float w =
              kSpline[static_cast<std::size_t>(dx + 2)] * kSpline[static_cast<std::size_t>(dy + 2)];
          blurred += w * varianceIn[q];
          blurWeight += w;
        }
      if (!(blurWeight > 0.0f)) continue;  // a texel without a usable normal
      const float scale =
          settings.luminanceSigma * std::sqrt(blurred / blurWeight) + guide.luminanceFloor;
      const float centreLuminance = luminance(colourIn[p]);
      std::array<Tap, 25> taps;
      int count = 0;
      for (int ty = -2; ty <= 2; ++ty)
        for (int tx = -2; tx <= 2; ++tx) {
          const int qx = x + tx * step, qy = y + ty * step;
          if (!guide.usable(qx, qy)) continue;
          const std::size_t q = guide.index(qx, qy);
          float w =
              kSpline[static_cast<std::size_t>(tx + 2)] * kSpline[static_cast<std::size_t>(ty + 2)];
          if (q != p) {
            const float gridDistance =
                static_cast<float>(step) * std::sqrt(static_cast<float>(tx * tx + ty * ty));
            w *= geometryWeight(guide, p, q, gridDistance, step, settings);
            if (w == 0.0f) continue;
            w *= std::exp(-std::abs(luminance(colourIn[q]) - centreLuminance) / scale);
            if (w == 0.0f) continue;
          }
          taps[static_cast<std::size_t>(count++)] = {q, w, static_cast<float>(tx),
                                                     static_cast<float>(ty)};
        }
      fitAtCentre(taps.data(), count, settings.linearFit, settings.slopeRidge, colourIn, varianceIn,
                  colourOut[p], varianceOut[p]);
    }
  });
}

// Spreads `amount` along one axis of the page (dx, dy: (1, 0) or (0, 1)): each usable texel's
// amount goes to the usable texels of its surface within `radius` on that line, in tent weights
// normalised per giving texel, so the sum over each surface is kept. Gathered in two passes (each
// giver's total weight, then each receiver's share) so that every texel is decided on its own.
std::vector<glm::vec3> spreadAlong(const PageGuide& guide, int dx, int dy, int radius,
                                   float creaseCosine, const std::vector<glm::vec3>& amount) {
  const std::size_t n = amount.size();
  auto line = [&](int x, int y, std::size_t p, auto&& visit) {
    for (int d = -radius; d <= radius; ++d) {
      if (!guide.usable(x + d * dx, y + d * dy)) continue;
      const std::size_t q = guide.index(x + d * dx, y + d * dy);
      if (q != p && !sameSurface(guide, p, q, creaseCosine)) continue;
      visit(q, static_cast<float>(radius + 1 - std::abs(d)));
    }
  };
  std::vector<float> giverWeight(n, 0.0f);
  forEachRow(guide.height, [&](int y) {
    for (int x = 0; x < guide.width; ++x) {
      if (!guide.usable(x, y)) continue;
      const std::size_t p = guide.index(x, y);
      float sum = 0.0f;
      line(x, y, p, [&](std::size_t, float w) { sum += w; });
      giverWeight[p] = sum;
    }
  });
  std::vector<glm::vec3> spread(n, glm::vec3(0.0f));
  forEachRow(guide.height, [&](int y) {
    for (int x = 0; x < guide.width; ++x) {
      if (!guide.usable(x, y)) continue;
      const std::size_t p = guide.index(x, y);
      glm::vec3 sum(0.0f);
      // sameSurface is symmetric, so p's neighbours on the line are the givers that reach p.
      line(x, y, p, [&](std::size_t q, float w) { sum += amount[q] * (w / giverWeight[q]); });
      spread[p] = sum;
    }
  });
  return spread;
}

// Puts back what the filter took: the residual (raw - filtered) of every texel, spread over the
// texels of its surface within `radius` along rows, then columns, and added to the filtered
// light. Why: the edge-stopping weighs a bright outlier least, since it differs most from its
// neighbours, so the filtered light alone is darker than the light baked (2.7% over a room at 4
// samples, 0.9% at 16); the residual is mostly zero-mean noise, which the spread averages down,
// and that bias, which it returns near where it came from. Each spread keeps the sum over each
// surface, so the sum over every connected set of a chart is kept (to rounding), and over any
// region much wider than the radius nearly so.
void returnResidual(const PageGuide& guide, int radius, float creaseCosine,
                    const std::vector<glm::vec3>& raw, std::vector<glm::vec3>& filtered) {
  std::vector<glm::vec3> residual(raw.size(), glm::vec3(0.0f));
  for (std::size_t p = 0; p < raw.size(); ++p)
    if (guide.feeds[p] && guide.chart[p] >= 0) residual[p] = raw[p] - filtered[p];
  const std::vector<glm::vec3> back = spreadAlong(
      guide, 0, 1, radius, creaseCosine, spreadAlong(guide, 1, 0, radius, creaseCosine, residual));
  for (std::size_t p = 0; p < raw.size(); ++p)
    if (guide.feeds[p] && guide.chart[p] >= 0) filtered[p] = glm::max(filtered[p] + back[p], 0.0f);
}

void denoisePage(PageView& view, const DenoiseSettings& settings) {
  LightmapPage& page = *view.page;
  const TexelSamples& samples = *view.samples;
  const std::size_t n = view.valid.size();
  if (n == 0 || n != static_cast<std::size_t>(samples.width) * samples.height ||
      page.sampledOverPi.size() != n || page.irradianceOverPi.size() != n ||
      view.chart.size() != n || samples.position.size() != n)
    return;
  // A texel whose light is not finite must not spread over the kernel's reach: it feeds nobody
  // and is given its neighbours' light like a texel inside geometry.
  std::vector<std::uint8_t> feeds = view.valid;
  std::vector<float> luminanceOf(n);
  double luminanceTotal = 0.0;
  std::size_t feedCount = 0;
  for (std::size_t i = 0; i < n; ++i) {
    luminanceOf[i] = luminance(page.sampledOverPi[i]);
    if (!std::isfinite(luminanceOf[i])) feeds[i] = 0;
    if (feeds[i]) luminanceTotal += luminanceOf[i], ++feedCount;
  }
  if (feedCount == 0) return;

  PageGuide guide;
  guide.width = samples.width;
  guide.height = samples.height;
  guide.chart = view.chart.data();
  // Views built by hand (tests) may come without regions: then each chart is one.
  guide.region = view.region.size() == n ? view.region.data() : view.chart.data();
  guide.feeds = feeds.data();
  guide.position = samples.position.data();
  guide.normal = samples.normal.data();
  guide.geometricNormal = samples.geometricNormal.data();
  measureTexelSizes(guide);
  guide.luminanceFloor = std::max(
      kMinLuminanceFloor, kLuminanceFloorFraction *
                              static_cast<float>(luminanceTotal / static_cast<double>(feedCount)));

  std::vector<glm::vec3> colour = page.sampledOverPi, nextColour(n);
  std::vector<float> variance = estimateNoiseVariance(guide, luminanceOf, settings.creaseCosine);
  std::vector<float> nextVariance(n);
  int step = 1;
  for (int iteration = 0; iteration < settings.iterations; ++iteration, step *= 2) {
    filterOnce(guide, step, settings, colour, variance, nextColour, nextVariance);
    colour.swap(nextColour);
    variance.swap(nextVariance);
  }
  if (settings.residualRadius > 0)
    returnResidual(guide, settings.residualRadius, settings.creaseCosine, page.sampledOverPi,
                   colour);

  for (std::size_t i = 0; i < n; ++i) {
    if (view.chart[i] < 0) continue;
    // Rounding may leave the direct part a hair below zero where there is none; a texel whose
    // light was not finite keeps no direct part either.
    glm::vec3 direct = glm::max(page.irradianceOverPi[i] - page.sampledOverPi[i], 0.0f);
    if (!std::isfinite(direct.r + direct.g + direct.b)) direct = glm::vec3(0.0f);
    page.irradianceOverPi[i] = direct + colour[i];
    page.sampledOverPi[i] = colour[i];
  }
}

}  // namespace

void denoiseIndirect(std::vector<PageView>& pages, const Atlas& atlas,
                     const DenoiseSettings& settings) {
  (void)atlas;  // charts come with the page views; the atlas is not needed beyond them
  for (PageView& view : pages) denoisePage(view, settings);
}

void denoiseIndirect(std::vector<PageView>& pages, const Atlas& atlas) {
  denoiseIndirect(pages, atlas, DenoiseSettings{});
}

}  // namespace lightbake::post
