// Loads a scene through the installed library and prints its triangle count.
#include <cstdio>

#include <lightbake/lightbake.h>

int main(int argc, char** argv) {
  if (argc != 2) return 2;
  try {
    const lightbake::Scene scene = lightbake::loadScene(argv[1]);
    std::printf("%zu\n", scene.triangleCount());
  } catch (const lightbake::Error& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 1;
  }
  return 0;
}
