// A program outside lightbake, built against the installed package as a user's would be.
//   consumer SCENE            prints the scene's triangle count
//   consumer SCENE DIR        also bakes it into DIR as `lightbake bake SCENE -o DIR --samples 4`
//                             does, through the same library calls (package_test.sh compares them)
#include <cstdio>

#include <lightbake/lightbake.h>

int main(int argc, char** argv) {
  if (argc != 2 && argc != 3) return 2;
  try {
    lightbake::Scene scene = lightbake::loadScene(argv[1]);
    std::printf("%zu\n", scene.triangleCount());
    if (argc == 2) return 0;
    const lightbake::PackOptions pack;
    lightbake::UnwrapOptions unwrap;
    unwrap.texelsPerUnit = lightbake::defaultTexelsPerUnit(scene, pack);  // the CLI's default
    lightbake::cutAtContacts(scene, unwrap);  // as the CLI does unless --no-contact-cuts
    lightbake::checkPackOptions(pack);
    const lightbake::Atlas atlas = lightbake::unwrapAndPack(scene, unwrap, pack);
    const lightbake::AtlasStats stats = lightbake::measureAtlas(scene, atlas, pack.padding);
    lightbake::BakeOptions bakeOptions;
    bakeOptions.samples = 4;
    bakeOptions.samples = lightbake::samplesPerTexel(bakeOptions);
    lightbake::BakeResult baked = lightbake::bake(scene, atlas, bakeOptions);
    const lightbake::PostStats post = lightbake::cleanLightmaps(scene, atlas, baked);
    lightbake::BakeOutputOptions files;
    files.folder = argv[2];
    lightbake::writeOutputs(
        scene, lightbake::encodeBakeOutputs(scene, atlas, stats, baked, &post, files, {}));
  } catch (const lightbake::Error& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 1;
  }
  return 0;
}
