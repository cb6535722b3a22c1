#!/usr/bin/env bash
# The light maps as a three.js user sees them: bakes the bundled example, a sky-lit room with a
# point light and a textured scene (tests/browser_scenes.cpp) with every PNG encoding, serves
# each with `lightbake view`, screenshots it in headless Chromium through web/lightbake-three
# from the file's camera, and compares with `lightbake render` of the same camera, size, exposure
# and tone curve (tests/browser_compare.mjs says what is measured and asserted).
#
# usage: tests/browser_test.sh <build-dir> <source-dir> <lightbake> <browser_scenes>
#
# Needs node and npm; installs npm's playwright-core (pinned) into <build-dir>/browser-test the
# first time, and Debian's chromium with apt-get when it is missing and this runs as root. Exit
# 0 all within bounds, 1 a measurement out of bounds or a step failed, 77 skipped (the reason
# printed): no node/npm, no three.js in <build-dir>/web, no chromium, no playwright-core.
# Nothing it starts outlives it (the servers are stopped by their ids; Chromium by playwright).
set -u

if [ "$#" -ne 4 ]; then
  echo "usage: $0 <build-dir> <source-dir> <lightbake> <browser_scenes>" >&2
  exit 2
fi
build=$(cd "$1" && pwd)
src=$(cd "$2" && pwd)
lightbake=$3
scenes=$4
skip() {
  echo "SKIPPED: $*"
  exit 77
}

command -v node >/dev/null 2>&1 && command -v npm >/dev/null 2>&1 || skip "node/npm not found"
[ -f "$build/web/node_modules/three/build/three.module.js" ] ||
  skip "three.js is not installed in $build/web (the build's npm ci failed: $build/web/npm-ci.log)"

chromium=${LIGHTBAKE_CHROMIUM:-$(command -v chromium || true)}
if [ -z "$chromium" ]; then
  if [ "$(id -u)" -eq 0 ] && command -v apt-get >/dev/null 2>&1; then
    echo "installing Debian's chromium (apt-get)"
    log="$build/browser-test-apt.log"
    export DEBIAN_FRONTEND=noninteractive
    { apt-get update -qq && apt-get install -y -qq --no-install-recommends chromium; } >"$log" 2>&1 ||
      skip "apt-get install chromium failed (log: $log)"
    chromium=$(command -v chromium || true)
  fi
  [ -n "$chromium" ] || skip "no chromium (Debian package chromium; install it as root, or set LIGHTBAKE_CHROMIUM)"
fi

# Pinned, like the glTF-Validator (tests/run_validator.sh).
playwright_version=1.66.1
prefix="$build/browser-test"
if [ ! -f "$prefix/node_modules/playwright-core/package.json" ] ||
   ! grep -q "\"version\": \"$playwright_version\"" "$prefix/node_modules/playwright-core/package.json"; then
  mkdir -p "$prefix" || { echo "cannot create $prefix" >&2; exit 1; }
  echo "installing playwright-core@$playwright_version into $prefix"
  log="$prefix/npm-install.log"
  npm install --no-audit --no-fund --prefix "$prefix" "playwright-core@$playwright_version" >"$log" 2>&1 ||
    skip "npm install of playwright-core failed (log: $log)"
fi

work="$build/browser"
rm -rf "$work"
mkdir -p "$work"
servers=()
stop_servers() {
  for pid in "${servers[@]}"; do kill -INT "$pid" 2>/dev/null; done
  for pid in "${servers[@]}"; do wait "$pid" 2>/dev/null; done
  servers=()
}
trap stop_servers EXIT

fail() {
  echo "FAIL: $*"
  exit 1
}
"$scenes" "$work/sources" >/dev/null || fail "browser_scenes"

# name, source, bake flags: small and fast (the bake's accuracy is not what is measured here;
# the same bytes reach both viewers).
cases=(
  "cornell|$src/examples/cornell_box.gltf|--texels-per-unit 24 --samples 64"
  "room|$work/sources/room.gltf|--texels-per-unit 12 --samples 64 --sky 0.8"
  "mixed|$work/sources/room_mixed.gltf|--texels-per-unit 12 --samples 64 --sky 0.8 --shadowmask"
  "textured|$work/sources/textured.gltf|--texels-per-unit 12 --samples 64 --sky 0.6"
  "bumpy|$work/sources/bumpy.gltf|--texels-per-unit 12 --samples 64 --sky 0.6 --directional sh"
)
size=320x240
config="$work/cases.txt"
: >"$config"
start=$(date +%s)
for c in "${cases[@]}"; do
  IFS='|' read -r name source flags <<<"$c"
  for encoding in linear srgb rgbm; do
    out="$work/$name-$encoding"
    # shellcheck disable=SC2086
    "$lightbake" bake "$source" -o "$out" $flags --png-encoding "$encoding" --seed 7 --quiet \
      >"$out.log" 2>&1 || fail "bake of $name ($encoding): $(tail -n 3 "$out.log")"
    glb=$(ls "$out"/*.glb)
    for tone in aces neutral; do
      "$lightbake" render "$glb" -o "$out/render-$tone.png" --size "$size" --tone "$tone" \
        >>"$out.log" 2>&1 || fail "render of $name ($encoding, $tone)"
    done
    for show in albedo lightmap; do
      "$lightbake" render "$glb" -o "$out/render-$show.png" --size "$size" --show "$show" \
        >>"$out.log" 2>&1 || fail "render of $name ($encoding, $show)"
    done
    echo "$name $encoding $glb $out" >>"$config"
  done
done
# A file without light maps: still shown, and the page says why it looks unlit.
mkdir -p "$work/unlit"
"$lightbake" convert "$work/sources/room.gltf" -o "$work/unlit/room.glb" >/dev/null 2>&1 ||
  fail "convert of the unlit room"
"$lightbake" render "$work/unlit/room.glb" -o "$work/unlit/render-aces.png" --size "$size" \
  >"$work/unlit.log" 2>&1 || fail "render of the unlit room"
echo "unlit none $work/unlit/room.glb $work/unlit" >>"$config"
echo "baked and rendered $(wc -l <"$config") files in $(($(date +%s) - start)) s"

# One server per file (each serves one .glb), on free ports.
urls="$work/urls.txt"
: >"$urls"
while read -r name encoding glb out; do
  "$lightbake" view "$glb" --no-open --port 0 >"$out/view.out" 2>"$out/view.err" &
  servers+=("$!")
  url=""
  for _ in $(seq 1 100); do
    url=$(sed -n 's|.* at \(http://127.0.0.1:[0-9]*/\) .*|\1|p' "$out/view.out")
    [ -n "$url" ] && break
    sleep 0.05
  done
  [ -n "$url" ] || fail "lightbake view $glb printed no URL: $(cat "$out/view.err")"
  echo "$name $encoding $out $url" >>"$urls"
done <"$config"
grep -q "no light maps" "$work/unlit/view.err" ||
  fail "view of a file without light maps does not say so: $(cat "$work/unlit/view.err")"

node "$src/tests/browser_compare.mjs" "$prefix" "$chromium" "$urls" "$size" "$src" "$work/results.json"
status=$?
stop_servers
for f in "$work"/*/view.err; do
  grep -q "stopped (SIGINT)" "$f" || { echo "FAIL: a server did not stop cleanly: $f"; status=1; }
done
exit $status
