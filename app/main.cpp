// The `lightbake` command: flags to options, options to library calls (commands.h). Exit codes
// by whose fault a failure is (exit_codes.h): 0 success, 1 bad input, 2 bad usage, 3 a bug;
// 130 / 143 for a run stopped by SIGINT / SIGTERM.
#include <map>
#include <string>

#include <CLI/CLI.hpp>

#include <lightbake/version.h>

#include "cli_util.h"
#include "commands.h"
#include "exit_codes.h"
#include "farm_cli.h"
#include "reference.h"
#include "view.h"

namespace {

using namespace lightbake::cli;

// How much memory the run may take and how large a texture is read: every command that loads.
void addLoadOptions(CLI::App* cmd, lightbake::LoadOptions& load) {
  cmd->add_option_function<std::string>(
         "--memory-limit",
         [&load](const std::string& text) { parseByteSize(text, load.memoryLimit); },
         "refuse, before allocating, what would take more memory than this (e.g. 8G, 512M; "
         "default: 3/4 of physical memory or of the cgroup's limit)")
      ->check([](const std::string& text) {
        std::uint64_t bytes = 0;
        return parseByteSize(text, bytes)
                   ? std::string()
                   : "\"" + text + "\" is not a size from 1M to 2^60 bytes (such as 8G or 512M)";
      });
  cmd->add_option("--max-texture-size", load.maxTextureSize,
                  "textures larger on a side are halved until they fit (with a warning)")
      ->check(wholeNumber(1, 65536))
      ->capture_default_str();
}

CLI::App* addInspect(CLI::App& app, InspectArgs& a) {
  CLI::App* cmd = app.add_subcommand("inspect", "Print what a scene holds");
  cmd->add_option("FILE", a.input, "scene (.gltf, .glb, .obj)")->required();
  cmd->add_flag("--json", a.json, "print JSON instead of text");
  addLoadOptions(cmd, a.load);
  return cmd;
}

CLI::App* addConvert(CLI::App& app, ConvertArgs& a) {
  CLI::App* cmd = app.add_subcommand(
      "convert", "Write a scene back as .glb or .gltf (lossless round trip; OBJ becomes glTF)");
  cmd->add_option("FILE", a.input, "scene (.gltf, .glb, .obj)")->required();
  cmd->add_option("-o,--output", a.output, "output .glb or .gltf")->required();
  addLoadOptions(cmd, a.load);
  return cmd;
}

// The input, the output folder and the unwrap and pack options: what `unwrap` and `bake` share.
void addUnwrapOptions(CLI::App* cmd, UnwrapArgs& a) {
  cmd->add_option("FILE", a.input, "scene (.gltf, .glb, .obj)")->required();
  cmd->add_option("-o,--output", a.outputDir, "output folder")->required();
  cmd->add_option("--exclude", a.load.exclude,
                  "leave this glTF node (and all under it) or OBJ group out of the bake: no light "
                  "map, no shadow, no light off it (repeat it, or NAME,NAME)")
      ->delimiter(',')
      ->expected(1)
      ->take_all();
  static const std::map<std::string, lightbake::UnwrapMode> modes{
      {"charts", lightbake::UnwrapMode::Charts}, {"axis", lightbake::UnwrapMode::Axis}};
  cmd->add_option("--unwrap", a.unwrap.mode,
                  "charts: planar groups on their own plane + LSCM (default); axis: world-axis "
                  "planar projection")
      ->transform(CLI::CheckedTransformer(modes, CLI::ignore_case));
  cmd->add_option_function<std::string>(
         "--texels-per-unit",
         [&a](const std::string& v) {
           a.autoDensity = v == "auto";
           if (!a.autoDensity) a.unwrap.texelsPerUnit = std::stof(v);
         },
         "texels per metre, or auto: 16, or more for a small scene so that it gets at least "
         "128K texels")
      ->check(CLI::Validator(
          [](std::string& text) -> std::string {
            std::string number = text;
            return text == "auto" || finiteNumber(Bound::Positive)(number).empty()
                       ? std::string()
                       : "must be auto or a positive finite number, not \"" + text + "\"";
          },
          "auto|NUMBER > 0"))
      ->default_str("auto");
  cmd->add_option("--max-size", a.pack.maxSize, "largest page side in texels")
      ->check(wholeNumber(8, 16384))
      ->capture_default_str();
  cmd->add_flag("--pow2,!--no-pow2", a.pack.pow2, "page sides are powers of two (default on)");
  cmd->add_flag("--contact-cuts,!--no-contact-cuts", a.contactCuts,
                "cut charts where geometry stands on or passes through a surface (a wall on a "
                "floor), so that no light crosses it at any density (default on)");
  cmd->add_option("--max-aspect", a.pack.maxAspect,
                  "the last page is no more elongated than this (width : height), at least 1")
      ->check(finiteNumber(Bound::Positive))
      ->capture_default_str();
  cmd->add_option("--padding", a.pack.padding, "empty texels between charts")
      ->check(wholeNumber(0))
      ->capture_default_str();
  cmd->add_option("--max-pages", a.pack.maxPages, "more pages than this is an error")
      ->check(wholeNumber(1))
      ->capture_default_str();
  addLoadOptions(cmd, a.load);
}

CLI::App* addUnwrap(CLI::App& app, UnwrapArgs& a) {
  CLI::App* cmd =
      app.add_subcommand("unwrap", "Make light-map UVs (TEXCOORD_1) and pack them into pages");
  addUnwrapOptions(cmd, a);
  cmd->add_flag("--quiet", a.quiet, "no progress on stderr");
  return cmd;
}

// What is baked: samples, bounces, sky, ambient occlusion, soft shadows, time.
void addLightingOptions(CLI::App* cmd, BakeArgs& a) {
  cmd->add_option("--samples", a.bake.samples, "paths per texel")
      ->check(wholeNumber(1))
      ->capture_default_str();
  cmd->add_option("--supersample", a.bake.supersample,
                  "N x N sample points spread over each texel (1-8): shadow edges anti-alias; "
                  "--samples is rounded up to a multiple of N^2, and lights without a size cost "
                  "N^2 shadow rays a texel")
      ->check(wholeNumber(1, 8))
      ->capture_default_str();
  cmd->add_option("--bounces", a.bake.bounces,
                  "indirect bounces after direct light at most (0: direct only); default: "
                  "until Russian roulette ends the path (converged, unbiased), at most " +
                      std::to_string(lightbake::kBounceCap))
      ->check(wholeNumber(0));
  cmd->add_option("--sky", a.sky,
                  "sky: constant radiance L or R G B, or an equirectangular image (.hdr)")
      ->expected(1, 3)
      ->check(checkSkyValue);
  cmd->add_option("--ao", a.bake.aoDistance,
                  "also bake ambient occlusion within this distance (metres) to ao_<k>.exr "
                  "(or .hdr, as --format) and ao_<k>.png")
      ->check(finiteNumber(Bound::Positive));
  cmd->add_option("--directional", a.directional,
                  "directional light maps: sh also bakes the L1 of the incoming light per texel "
                  "(directional_<k>.exr and a PNG in the .glb, extras.lightbake.directional), "
                  "for normal maps; none: the flat light map alone")
      ->capture_default_str()
      ->check(CLI::IsMember({"none", "sh"}));
  cmd->add_option("--probes", a.probes,
                  "light probes (L2 SH of incoming radiance) to probes.json: auto (a grid over "
                  "the scene, at most 2048), grid SPACING (metres), or a JSON file of points")
      ->expected(1, 2);
  cmd->add_option("--probe-samples", a.probeSamples, "rays per light probe")
      ->capture_default_str()
      ->check(wholeNumber(16));
  cmd->add_flag("--shadowmask", a.bake.shadowmask,
                "lights with extras.lightbake.mode \"mixed\" (4 at most) leave their direct light "
                "out of the light map: their shadows go to shadowmask_<k>.png (a channel each, "
                "also in the .glb) for real-time lighting times the mask");
  cmd->add_option("--light-radius", a.bake.lightRadiusOverride,
                  "soft shadows: radius of every point and spot light (metres), replacing "
                  "extras.lightbake.radius")
      ->check(finiteNumber(Bound::NonNegative));
  cmd->add_option("--sun-angle", a.bake.sunAngleOverrideDegrees,
                  "soft shadows: angular diameter of every directional light (degrees), "
                  "replacing extras.lightbake.angularDiameter")
      ->check(finiteNumber(Bound::NonNegative, 90));
  cmd->add_option("--time-budget", a.bake.timeBudgetSeconds,
                  "stop after the pass that spends this many seconds")
      ->check(finiteNumber(Bound::Positive));
}

// What is written: the float formats and the PNG encoding.
void addFileOptions(CLI::App* cmd, BakeArgs& a) {
  cmd->add_option("--format", a.format,
                  "light-map files beside the scene: exr (half float), hdr (Radiance RGBE) or "
                  "both; E/pi, linear")
      ->capture_default_str()
      ->check(CLI::IsMember({"exr", "hdr", "both"}));
  cmd->add_option("--png-encoding", a.pngEncoding,
                  "light maps in the .glb: linear (texel x intensity = E), srgb (sRGB curve) "
                  "or rgbm (RGB x A x 16, linear); see README")
      ->capture_default_str()
      ->check(CLI::IsMember({"linear", "srgb", "rgbm"}));
}

// The clean-up after the bake.
void addPostOptions(CLI::App* cmd, BakeArgs& a) {
  cmd->add_option("--backface-tolerance", a.post.backfaceTolerance,
                  "a texel whose rays see more than this fraction of back faces is inside "
                  "geometry: invalid, refilled from its chart")
      ->check(finiteNumber(Bound::NonNegative, 1))
      ->capture_default_str();
  static const std::map<std::string, bool> onOff{{"on", true}, {"off", false}};
  cmd->add_option("--denoise", a.post.denoise,
                  "on|off: edge-aware filter on the sampled (noisy) light; lights without a size "
                  "stay sharp (default on)")
      ->transform(CLI::CheckedTransformer(onOff, CLI::ignore_case));
  cmd->add_flag("!--no-stitch", a.post.stitchSeams,
                "leave light steps across chart seams as baked");
  cmd->add_flag("!--no-unocclude", a.bake.unocclude,
                "leave texel samples inside geometry where they are (they are refilled)");
  cmd->add_option("--double-sided", a.doubleSided,
                  "which side of a double-sided surface its light map holds: auto (per chart, "
                  "the side the scene encloses: walls modelled facing out), front (the side "
                  "its normal faces) or both (each side its own chart and light map, exported as "
                  "a second, back-facing primitive)")
      ->capture_default_str()
      ->check(CLI::IsMember({"auto", "front", "both"}));
}

// Bake farms: shards, checkpoints, resume (README "Bake farms").
void addFarmOptions(CLI::App* cmd, BakeArgs& a) {
  cmd->add_option("--shard", a.shard,
                  "I/N: bake shard I (from 0) of N of the texels and write its raw sums to the "
                  "output folder as shard-I-of-N.lbpart, for `lightbake merge`")
      ->check([](const std::string& text) {
        int i = 0, n = 0;
        return parseShard(text, i, n)
                   ? std::string()
                   : "\"" + text +
                         "\" is not I/N with 0 <= I < N <= " + std::to_string(kMaxShardCount);
      });
  cmd->add_option("--checkpoint", a.checkpoint,
                  "after each pass, write the running sums to DIR (checkpoint-I-of-N.lbpart), "
                  "whole or not at all")
      ->type_name("DIR");
  cmd->add_option("--resume", a.resume,
                  "go on from the checkpoint in DIR (written by --checkpoint, also with more "
                  "--samples than it holds), checkpointing there")
      ->type_name("DIR");
}

CLI::App* addBake(CLI::App& app, BakeArgs& a) {
  CLI::App* cmd =
      app.add_subcommand("bake", "Unwrap, then bake light maps (E/pi, linear) by ray tracing");
  addUnwrapOptions(cmd, a.unwrap);
  cmd->add_flag("--keep-uv", a.unwrap.keepUv,
                "bake the scene's own light-map UVs (TEXCOORD_1) instead of unwrapping; "
                "pages as recorded by an earlier lightbake run, else sized by "
                "--texels-per-unit");
  addLightingOptions(cmd, a);
  addFileOptions(cmd, a);
  addPostOptions(cmd, a);
  cmd->add_flag("--quiet", a.quiet, "no progress on stderr");
  cmd->add_option("--seed", a.bake.seed, "random seed")->capture_default_str();
  cmd->add_option("--threads", a.bake.threads, "0: all cores")->check(wholeNumber(0));
  addFarmOptions(cmd, a);
  return cmd;
}

// Merges the shards of a sharded bake into what `bake` would have written.
CLI::App* addMerge(CLI::App& app, MergeArgs& a) {
  CLI::App* cmd = app.add_subcommand(
      "merge",
      "Finish a bake from the parts of its shards (bake --shard I/N): the same files "
      "as one `bake` of the scene");
  cmd->add_option("PART", a.parts, "part files, or folders of shard-*-of-*.lbpart")->required();
  cmd->add_option("-o,--output", a.outputDir, "output folder")->required();
  cmd->add_option("--threads", a.threads, "0: all cores")->check(wholeNumber(0));
  cmd->add_flag("--quiet", a.quiet, "no progress on stderr");
  return cmd;
}

// The bake's flags as a part file stores them (with -o added), parsed as `bake` parses its own.
BakeArgs parseStoredBakeFlags(const std::vector<std::string>& flags, const std::string& file) {
  CLI::App app;
  BakeArgs a;
  addBake(app, a);
  std::vector<std::string> args = {"lightbake", "bake"};
  args.insert(args.end(), flags.begin(), flags.end());
  std::vector<char*> argv;
  for (std::string& arg : args) argv.push_back(arg.data());
  try {
    app.parse(static_cast<int>(argv.size()), argv.data());
  } catch (const CLI::ParseError& e) {
    throw lightbake::Error(file + ": its bake flags do not parse: " + e.what());
  }
  return a;
}

CLI::App* addRender(CLI::App& app, RenderArgs& a) {
  CLI::App* cmd = app.add_subcommand(
      "render", "Draw a baked scene as a real-time engine would (light map x albedo + emission)");
  cmd->add_option("FILE", a.input, "baked scene (.glb, .gltf)")->required();
  cmd->add_option("-o,--output", a.output,
                  "image: .png (tone-mapped sRGB) or .exr (linear radiance)")
      ->required()
      ->check([](const std::string& path) {
        const std::string ext = lowerExtension(path);
        return ext == ".png" || ext == ".exr" ? std::string()
                                              : std::string("the output must end in .png or .exr");
      });
  cmd->add_option("--camera", a.camera,
                  "glTF camera by name (default: the first); auto: one framing the "
                  "scene (the default when the file has none)");
  cmd->add_option("--size", a.size,
                  "WIDTHxHEIGHT (default 1024 wide, high as the camera's aspect ratio or 4:3)")
      ->check([](const std::string& text) {
        int w = 0, h = 0;
        return parseImageSize(text, w, h)
                   ? std::string()
                   : "\"" + text + "\" is not WIDTHxHEIGHT with each in 1..16384";
      });
  cmd->add_option("--show", a.show, "lit (default), lightmap, albedo, charts or validity")
      ->check(CLI::IsMember({"lit", "lightmap", "albedo", "charts", "validity"}));
  cmd->add_option("--exposure", a.exposure,
                  "stops of exposure before the tone curve (lit and lightmap; default 0), or "
                  "auto: the log-average luminance shows as mid grey")
      ->check([](const std::string& text) {
        float stops = 0.0f;
        return text == "auto" || parseStops(text, stops)
                   ? std::string()
                   : "must be auto or a number of stops from -64 to 64, not \"" + text + "\"";
      });
  static const std::map<std::string, lightbake::ToneCurve> tones{
      {"aces", lightbake::ToneCurve::Aces}, {"neutral", lightbake::ToneCurve::Neutral}};
  cmd->add_option("--tone", a.render.tone,
                  "tone curve (lit and lightmap): aces (three.js's ACESFilmicToneMapping, "
                  "default) or neutral (three.js's NeutralToneMapping, Khronos PBR Neutral)")
      ->transform(CLI::CheckedTransformer(tones, CLI::ignore_case));
  cmd->add_option("--supersample", a.render.supersample, "samples per pixel along each axis")
      ->check(wholeNumber(1, 8))
      ->capture_default_str();
  cmd->add_option("--threads", a.render.threads, "0: all cores")->check(wholeNumber(0));
  cmd->add_flag("--probe-test", a.probeTest,
                "draw spheres lit by the interpolated light probes (probes.json beside the "
                "input, or --probes-file) at --probe-points, or at up to 27 valid probes");
  cmd->add_option("--probes-file", a.probesFile, "probes.json for --probe-test");
  cmd->add_option("--probe-points", a.probePoints,
                  "--probe-test's sphere centres: \"x,y,z;x,y,z;...\" (metres)");
  cmd->add_option("--probe-radius", a.probeRadius,
                  "--probe-test's sphere radius (metres); default 2% of the scene's diagonal")
      ->check(finiteNumber(Bound::Positive));
  addReferenceOptions(cmd, a.reference);
  addLoadOptions(cmd, a.load);
  return cmd;
}

CLI::App* addView(CLI::App& app, ViewArgs& a) {
  CLI::App* cmd = app.add_subcommand(
      "view", "Open a baked .glb in the browser (three.js with lightbake's loader plugin)");
  cmd->add_option("FILE", a.input, "baked scene (.glb)")->required();
  cmd->add_option("--port", a.port, "port on 127.0.0.1 (0: any free one)")
      ->check(wholeNumber(0, 65535))
      ->capture_default_str();
  cmd->add_flag("!--no-open", a.open, "print the URL only; do not start a browser");
  return cmd;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"lightbake: bakes static lighting into light maps"};
  app.require_subcommand(1);
  app.set_version_flag("--version", std::string("lightbake ") + lightbake::kVersion);
  InspectArgs inspectArgs;
  ConvertArgs convertArgs;
  UnwrapArgs unwrapArgs;
  BakeArgs bakeArgs;
  RenderArgs renderArgs;
  CLI::App* inspect = addInspect(app, inspectArgs);
  CLI::App* convert = addConvert(app, convertArgs);
  CLI::App* unwrap = addUnwrap(app, unwrapArgs);
  CLI::App* bake = addBake(app, bakeArgs);
  CLI::App* render = addRender(app, renderArgs);
  ViewArgs viewArgs;
  CLI::App* view = addView(app, viewArgs);
  CompareArgs compareArgs;
  CLI::App* compare = addCompare(app, compareArgs);
  MergeArgs mergeArgs;
  CLI::App* merge = addMerge(app, mergeArgs);
  // The bake's arguments as given, which a farm's sums files store
  if (argc > 1 && std::string(argv[1]) == "bake") bakeArgs.flags.assign(argv + 2, argv + argc);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? kSuccess : kBadUsage;
  }
  return runReportingErrors(
      [&] {
        if (*inspect) return runInspect(inspectArgs);
        if (*convert) return runConvert(convertArgs);
        if (*unwrap) return runUnwrap(unwrapArgs);
        if (*bake) return runBake(bakeArgs);
        if (*render) return runRender(renderArgs);
        if (*view) return runView(viewArgs);
        if (*compare) return runCompare(compareArgs);
        if (*merge) return runMerge(mergeArgs, parseStoredBakeFlags);
        return kSuccess;
      },
      stderr);
}
