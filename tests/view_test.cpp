// `lightbake view`'s file mapping: what a request path may name (app/view.h), and where the web
// files are looked for.
#include <gtest/gtest.h>

#include <cstdlib>
#include <string>

#include "view.h"

namespace lightbake::cli {
namespace {

namespace fs = std::filesystem;

TEST(View, ServesOnlyTheViewerThePluginAndThreeJs) {
  const fs::path root = "/srv/web";
  EXPECT_EQ(view::staticFileFor(root, "/"), root / "viewer/index.html");
  EXPECT_EQ(view::staticFileFor(root, "/viewer/viewer.js"), root / "viewer/viewer.js");
  EXPECT_EQ(view::staticFileFor(root, "/lightbake-three/png.js"), root / "lightbake-three/png.js");
  EXPECT_EQ(view::staticFileFor(root, "/three/build/three.module.js"),
            root / "node_modules/three/build/three.module.js");
  EXPECT_EQ(view::staticFileFor(root, "/three/examples/jsm/loaders/GLTFLoader.js"),
            root / "node_modules/three/examples/jsm/loaders/GLTFLoader.js");
  EXPECT_EQ(view::staticFileFor(root, "/viewer/view%65r.js"), root / "viewer/viewer.js");
  for (const char* refused : {"",
                              "viewer/viewer.js",
                              "/viewer",
                              "/viewer/",
                              "/viewer//viewer.js",
                              "/viewer/./viewer.js",
                              "/viewer/../viewer/index.html",
                              "/viewer/%2e%2e/etc/passwd",
                              "/viewer/%2E%2E/x",
                              "/../etc/passwd",
                              "/three/package.json",
                              "/three/src/Three.js",
                              "/three/build",
                              "/three/examples/jsm",
                              "/three/examples/fonts/x.json",
                              "/node_modules/three/package.json",
                              "/viewer/a%00b",
                              "/viewer/a%2",
                              "/viewer/a%zz",
                              "/viewer/..\\x",
                              "/scene.glb",
                              "/etc/passwd",
                              "/viewer/%2f%2e%2e%2fx"})
    EXPECT_TRUE(view::staticFileFor(root, refused).empty()) << refused;
}

TEST(View, ContentTypes) {
  EXPECT_STREQ(view::contentTypeOf("a/b.JS"), "text/javascript; charset=utf-8");
  EXPECT_STREQ(view::contentTypeOf("index.html"), "text/html; charset=utf-8");
  EXPECT_STREQ(view::contentTypeOf("x.bin"), "application/octet-stream");
}

TEST(View, WebFilesBesideTheBinaryThenInstalled) {
  unsetenv("LIGHTBAKE_WEB_DIR");
  const auto candidates = view::webRootCandidates("/opt/lb/bin/lightbake");
  ASSERT_EQ(candidates.size(), 2u);
  EXPECT_EQ(candidates[0], fs::path("/opt/lb/bin/web"));
  EXPECT_EQ(candidates[1], fs::path("/opt/lb/share/lightbake/web"));
  setenv("LIGHTBAKE_WEB_DIR", "/elsewhere", 1);
  EXPECT_EQ(view::webRootCandidates("/opt/lb/bin/lightbake").front(), fs::path("/elsewhere"));
  unsetenv("LIGHTBAKE_WEB_DIR");
}

}  // namespace
}  // namespace lightbake::cli
