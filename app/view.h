// `lightbake view FILE.glb`: a local static HTTP server for the viewer page (web/viewer), the
// three.js loader plugin (web/lightbake-three), three.js itself (npm, pinned in
// web/package-lock.json, installed by the build) and the one .glb, bound to 127.0.0.1 only.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace lightbake::cli {

struct ViewArgs {
  std::string input;
  int port = 8737;   // 0: any free port
  bool open = true;  // xdg-open the page
};

// Serves until SIGINT or SIGTERM; returns 0 then. Throws Error (exit 1) for a file that is not
// a readable .glb, a port in use (naming it), or web files that are missing (naming where they
// were looked for).
int runView(const ViewArgs& a);

namespace view {

// Where the web files are looked for, in order: $LIGHTBAKE_WEB_DIR; `web` beside the binary (the
// build tree: the build copies web/ there and installs three.js into it); ../share/lightbake/web
// beside the binary (an installed lightbake).
std::vector<std::filesystem::path> webRootCandidates(const std::filesystem::path& executable);

// The file under `webRoot` that `target` (a request's path, before its query) names, or empty
// when it names none that may be served: percent-decoded; only /, /viewer/..., /lightbake-three/...
// and three.js's build/ and examples/jsm/ (/three/...); no empty, "." or ".." segments, no
// backslashes or NULs. The .glb and /info.json are answered before this.
std::filesystem::path staticFileFor(const std::filesystem::path& webRoot,
                                    const std::string& target);

// "text/javascript; charset=utf-8" and so on, by extension.
const char* contentTypeOf(const std::filesystem::path& file);

}  // namespace view
}  // namespace lightbake::cli
