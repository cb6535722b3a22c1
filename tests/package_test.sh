#!/usr/bin/env bash
# `cmake --install` then find_package(lightbake) from a separate project, which must build, load
# the example scene, and bake it into the same files as the installed `lightbake bake`.
# usage: tests/package_test.sh <build-dir> <source-dir>
set -euo pipefail
build=$1
src=$2
work="$build/package_test"
rm -rf "$work"
cmake --install "$build" --prefix "$work/prefix" >/dev/null
# The consumer is built by the same compiler as the package: a sanitized package (make sanitize)
# links the sanitizers' runtime of its compiler.
compiler=$(sed -n 's/^CMAKE_CXX_COMPILER:[A-Z]*=//p' "$build/CMakeCache.txt")
cmake -S "$src/tests/package_consumer" -B "$work/consumer" -G Ninja \
  -DCMAKE_PREFIX_PATH="$work/prefix" -DCMAKE_BUILD_TYPE=Release \
  ${compiler:+-DCMAKE_CXX_COMPILER="$compiler"} >/dev/null
cmake --build "$work/consumer" >/dev/null
scene="$src/examples/cornell_box.gltf"
triangles=$("$work/consumer/consumer" "$scene")
[ -x "$work/prefix/bin/lightbake" ] || { echo "FAIL: lightbake not installed"; exit 1; }
# lightbake view's web files, where the installed binary looks for them (when the build has them).
if [ -f "$build/web/node_modules/three/build/three.module.js" ]; then
  for f in viewer/index.html lightbake-three/index.js node_modules/three/build/three.module.js \
      node_modules/three/examples/jsm/loaders/GLTFLoader.js; do
    [ -f "$work/prefix/share/lightbake/web/$f" ] || { echo "FAIL: share/lightbake/web/$f not installed"; exit 1; }
  done
fi
if [ "$triangles" != 32 ]; then
  echo "FAIL: the consumer read $triangles triangles, expected 32"
  exit 1
fi
"$work/consumer/consumer" "$scene" "$work/library" >/dev/null
"$work/prefix/bin/lightbake" bake "$scene" -o "$work/cli" --samples 4 --quiet 2>/dev/null
# Every file but report.json (whose timings differ from run to run) has the same bytes.
(cd "$work/cli" && ls) >"$work/cli.list"
(cd "$work/library" && ls) >"$work/library.list"
cmp -s "$work/cli.list" "$work/library.list" ||
  { echo "FAIL: the consumer wrote other files than the CLI: $(cat "$work/library.list")"; exit 1; }
while read -r f; do
  [ "$f" = report.json ] && continue
  cmp -s "$work/cli/$f" "$work/library/$f" || { echo "FAIL: $f differs from the CLI's"; exit 1; }
done <"$work/cli.list"
echo "installed package works: the consumer read $triangles triangles and baked the CLI's files"
