// The directional light maps' clean-up (LightmapPage::directional, r = M1 / M0 of the incoming
// radiance's luminance): filtered with the light map's own edges, so that r changes where the
// light map does and nowhere else.
//
// r is a ratio, so a texel's filtered r is the ratio of its neighbours' summed moments: each
// neighbour's r weighs by its light map luminance (its M0, up to the cosine's factor) times a
// 5 x 5 B3-spline tap, a-trous spread 1, 2, 4 texels apart (as denoise.cpp), and the taps stop
// where the filtered light map L0 differs by more than kEdgeFraction of the brighter of the two
// (a Gaussian in that difference: a shadow edge, a light's boundary; L1 does not ring across
// them, nor blur into them: a bright texel's weight, its luminance, would otherwise carry its
// r far into a dark one even through a small tap), at
// another linked region of the chart, and at normal creases. A convex combination of vectors of
// length <= 1, the result stays of length <= 1. The refill, the seam stitch and the dilation
// then treat r with the light map (fill.cpp, seams.cpp).
#include <array>
#include <cmath>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "core/math.h"
#include "post_internal.h"

namespace lightbake::post {

namespace {

constexpr std::array<float, 5> kTap = {1.0f / 16, 1.0f / 4, 3.0f / 8, 1.0f / 4, 1.0f / 16};
constexpr int kIterations = 3;  // taps 1, 2, 4 apart: 14 texels at most
// Two texels whose L0 luminance differs by this share of the brighter one weigh exp(-1), twice
// it exp(-4).
constexpr float kEdgeFraction = 0.1f;
// Shading normals meeting at a cosine under this never mix (as the denoiser's crease).
constexpr float kCreaseCosine = 0.9f;

void filterPage(PageView& view) {
  LightmapPage& page = *view.page;
  const std::size_t n = view.valid.size();
  if (page.directional.size() != n || page.irradianceOverPi.size() != n ||
      view.samples->normal.size() != n || n == 0)
    return;
  const int width = page.width, height = page.height;
  const std::vector<std::int32_t>& group = view.region.size() == n ? view.region : view.chart;
  std::vector<float> level(n, 0.0f);
  for (std::size_t i = 0; i < n; ++i)
    if (view.valid[i]) {
      const float l = luminance(page.irradianceOverPi[i]);
      level[i] = std::isfinite(l) && l > 0.0f ? l : 0.0f;
    }
  std::vector<glm::vec3> in = page.directional, out(n);
  int step = 1;
  for (int iteration = 0; iteration < kIterations; ++iteration, step *= 2) {
    tbb::parallel_for(tbb::blocked_range<int>(0, height, 8),
                      [&](const tbb::blocked_range<int>& rows) {
                        for (int y = rows.begin(); y != rows.end(); ++y)
                          for (int x = 0; x < width; ++x) {
                            const std::size_t p = static_cast<std::size_t>(y) * width + x;
                            out[p] = in[p];
                            if (!view.valid[p] || !(level[p] > 0.0f)) continue;
                            const glm::vec3& normal = view.samples->normal[p];
                            glm::vec3 sum(0.0f);
                            float weightSum = 0.0f;
                            for (int ty = -2; ty <= 2; ++ty)
                              for (int tx = -2; tx <= 2; ++tx) {
                                const int qx = x + tx * step, qy = y + ty * step;
                                if (qx < 0 || qy < 0 || qx >= width || qy >= height) continue;
                                const std::size_t q = static_cast<std::size_t>(qy) * width + qx;
                                if (!view.valid[q] || group[q] != group[p] || !(level[q] > 0.0f))
                                  continue;
                                if (glm::dot(normal, view.samples->normal[q]) < kCreaseCosine)
                                  continue;
                                const float edge = std::abs(level[q] - level[p]) /
                                                   (kEdgeFraction * std::max(level[p], level[q]));
                                const float w = kTap[static_cast<std::size_t>(tx + 2)] *
                                                kTap[static_cast<std::size_t>(ty + 2)] *
                                                std::exp(-edge * edge) * level[q];
                                sum += w * in[q];
                                weightSum += w;
                              }
                            if (weightSum > 0.0f) out[p] = sum / weightSum;
                          }
                      });
    in.swap(out);
  }
  page.directional = std::move(in);
}

}  // namespace

void filterDirectional(std::vector<PageView>& pages) {
  for (PageView& view : pages) filterPage(view);
}

}  // namespace lightbake::post
