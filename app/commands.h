// The subcommands of `lightbake`: each takes what its flags set and makes the library calls.
// Library errors propagate (exit_codes.h maps them); each returns its exit code.
#pragma once

#include <string>
#include <vector>

#include <lightbake/lightbake.h>

namespace lightbake::cli {

struct InspectArgs {
  std::string input;
  LoadOptions load;
  bool json = false;  // describeSceneJson instead of the text summary
};

struct ConvertArgs {
  std::string input, output;
  LoadOptions load;
};

struct UnwrapArgs {
  std::string input, outputDir;
  LoadOptions load;  // its memory limit is the bake's too
  UnwrapOptions unwrap;
  PackOptions pack;
  bool keepUv = false;      // bake the scene's own TEXCOORD_1 instead of unwrapping
  bool contactCuts = true;  // cutAtContacts before the unwrap
  bool autoDensity = true;  // --texels-per-unit auto: defaultTexelsPerUnit (pack.h), not unwrap's
  bool quiet = false;       // no progress on stderr
};

struct BakeArgs {
  UnwrapArgs unwrap;
  BakeOptions bake;
  PostOptions post;
  std::vector<std::string> sky;  // L, R G B, or an equirectangular image's file
  bool quiet = false;
  std::string format = "exr";        // lightmap_<k>.exr, .hdr or both
  std::string directional = "none";  // --directional: none or sh (BakeOptions::directional)
  std::string pngEncoding = "rgbm";  // of the PNGs in the .glb (lightmap_encoding.h)
  std::string doubleSided = "auto";  // BakeOptions::doubleSided: auto or front
  // --probes auto | grid SPACING | FILE (probes.h): light probes to probes.json; empty: none.
  std::vector<std::string> probes;
  int probeSamples = 1024;  // --probe-samples (ProbeOptions::samples)
  // Bake farms (farm_cli.h): --shard I/N, --checkpoint DIR, --resume DIR; and the arguments
  // after `bake` as given, which a farm's sums files store.
  std::string shard, checkpoint, resume;
  std::vector<std::string> flags;
};

// `lightbake merge PART... -o OUT`: the parts (files, or folders of shard-*.lbpart) of one bake.
struct MergeArgs {
  std::vector<std::string> parts;
  std::string outputDir;
  int threads = 0;
  bool quiet = false;
};

// render --reference: the path tracer's samples and the light, as `bake` takes it.
struct ReferenceArgs {
  bool enabled = false;
  ReferenceOptions options;
  std::vector<std::string> sky;  // as BakeArgs::sky
};

struct RenderArgs {
  std::string input, output, camera, size, show = "lit", exposure = "0";
  LoadOptions load;
  RenderOptions render;
  ReferenceArgs reference;
  // --probe-test: spheres lit by the light probes (drawProbeSpheres, render.h).
  bool probeTest = false;
  std::string probesFile, probePoints;  // default: probes.json beside the input; valid probes
  float probeRadius = 0.0f;             // 0: 2% of the scene's bounding-box diagonal
};

// --sky L, --sky R G B, or --sky FILE (an equirectangular image, loaded into `skyMap`).
void setSky(const std::vector<std::string>& sky, BakeOptions& options, EnvironmentMap& skyMap);

int runInspect(const InspectArgs& a);
int runConvert(const ConvertArgs& a);
int runUnwrap(const UnwrapArgs& a);
// A bake; with `parts`, the merge of a sharded one (farm_cli.h): their sums instead of tracing.
int runBake(const BakeArgs& a, const std::vector<BakeSums>* parts = nullptr);
int runRender(RenderArgs a);

}  // namespace lightbake::cli
