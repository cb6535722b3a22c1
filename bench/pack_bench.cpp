// pack_bench: the pack stage alone, timed apart from the unwrap.
//
//   pack_bench SCENE TEXELS_PER_UNIT [--pow2|--no-pow2] [REPEAT] [PADDING]
//       Loads SCENE, cuts it at contacts and unwraps it as `lightbake unwrap` does, then packs
//       the charts REPEAT times (default 5) with --max-size 2048 --max-pages 64 and the padding
//       (default 2), and prints one line: the least pack time in seconds, the mean CPU seconds
//       (all threads) per packing, the pages, the
//       utilization, overlapping texels and padding violations (measured by
//       lightbake::measureAtlas on the final UVs). bench/atlas_vs_xatlas.py times whole runs;
//       this tool is for comparing packers on the same charts.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>

#include <sys/resource.h>

#include <lightbake/lightbake.h>

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr,
                 "usage: pack_bench SCENE TEXELS_PER_UNIT [--pow2|--no-pow2] [REPEAT] [PADDING]\n");
    return 2;
  }
  try {
    lightbake::Scene scene = lightbake::loadScene(argv[1]);
    lightbake::UnwrapOptions unwrap;
    unwrap.texelsPerUnit = std::strtof(argv[2], nullptr);
    lightbake::PackOptions pack;
    pack.maxPages = 64;
    int repeat = 5;
    if (argc > 3) pack.pow2 = std::string(argv[3]) != "--no-pow2";
    if (argc > 4) repeat = std::max(1, std::atoi(argv[4]));
    if (argc > 5) pack.padding = std::atoi(argv[5]);
    lightbake::cutAtContacts(scene, unwrap);
    const lightbake::Charts charts = lightbake::unwrap(scene, unwrap);
    double best = 1e30;
    lightbake::Atlas atlas;
    // CPU seconds of the whole process (every thread), per packing: steadier than the wall
    // clock on a machine that others share.
    auto cpuSeconds = [] {
      rusage u{};
      getrusage(RUSAGE_SELF, &u);
      return u.ru_utime.tv_sec + u.ru_stime.tv_sec +
             1e-6 * (u.ru_utime.tv_usec + u.ru_stime.tv_usec);
    };
    const double cpuStart = cpuSeconds();
    for (int k = 0; k < repeat; ++k) {
      const auto start = std::chrono::steady_clock::now();
      atlas = lightbake::pack(scene, charts, pack);
      best = std::min(
          best, std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
    }
    const double cpu = (cpuSeconds() - cpuStart) / repeat;
    const lightbake::AtlasStats stats = lightbake::measureAtlas(scene, atlas, pack.padding);
    std::string pages;
    for (const lightbake::PageSize& p : atlas.pages)
      pages +=
          (pages.empty() ? "" : ",") + std::to_string(p.width) + "x" + std::to_string(p.height);
    std::printf(
        "charts %zu pack %.4f s cpu %.4f s pages %s util %.4f overlap %lld violations %lld\n",
        stats.charts, best, cpu, pages.c_str(), stats.utilization, stats.overlappingTexels,
        stats.paddingViolations);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "pack_bench: %s\n", e.what());
    return 1;
  }
  return 0;
}
