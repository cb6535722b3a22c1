#!/usr/bin/env bash
# `cmake --install` then find_package(lightbake) from a separate project, which must build and
# load the example scene.
# usage: tests/package_test.sh <build-dir> <source-dir>
set -euo pipefail
build=$1
src=$2
work="$build/package_test"
rm -rf "$work"
cmake --install "$build" --prefix "$work/prefix" >/dev/null
cmake -S "$src/tests/package_consumer" -B "$work/consumer" -G Ninja \
  -DCMAKE_PREFIX_PATH="$work/prefix" -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$work/consumer" >/dev/null
triangles=$("$work/consumer/consumer" "$src/examples/cornell_box.gltf")
[ -x "$work/prefix/bin/lightbake" ] || { echo "FAIL: lightbake not installed"; exit 1; }
if [ "$triangles" != 32 ]; then
  echo "FAIL: the consumer read $triangles triangles, expected 32"
  exit 1
fi
echo "installed package works: the consumer read $triangles triangles"
