#!/usr/bin/env bash
# The CLI's contract: exit 0 on success, 1 on bad input (message names the file), 2 on bad
# usage; no output file when the input is bad.
# usage: tests/cli_test.sh <lightbake-binary> <source-dir>
set -u
bin=$1
src=$2
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
failures=0
passed=0

expect() {  # expect <code> <description> <command...>
  local want=$1 what=$2
  shift 2
  "$@" >"$tmp/stdout" 2>"$tmp/stderr"
  local got=$?
  if [ "$got" -ne "$want" ]; then
    echo "FAIL: $what: exit $got, expected $want"
    sed 's/^/  stderr: /' "$tmp/stderr" | head -5
    failures=$((failures + 1))
  else
    passed=$((passed + 1))
  fi
}

expect 2 "no subcommand" "$bin"
expect 2 "unknown subcommand" "$bin" frobnicate
expect 2 "inspect without a file" "$bin" inspect
expect 2 "unknown option" "$bin" inspect --no-such-option "$src/examples/cornell_box.gltf"
expect 0 "--help" "$bin" --help
expect 0 "inspect --help" "$bin" inspect --help
expect 0 "convert --help" "$bin" convert --help
expect 0 "inspect the example" "$bin" inspect "$src/examples/cornell_box.gltf"
expect 0 "inspect --json the example" "$bin" inspect --json "$src/examples/cornell_box.gltf"
grep -q '"triangles": 32' "$tmp/stdout" || { echo "FAIL: inspect --json lacks the triangle count"; failures=$((failures + 1)); }

expect 1 "inspect a missing file" "$bin" inspect "$tmp/missing.glb"
grep -q "missing.glb" "$tmp/stderr" || { echo "FAIL: the error does not name the file"; failures=$((failures + 1)); }

printf 'this is not a scene' > "$tmp/junk.gltf"
expect 1 "inspect junk" "$bin" inspect "$tmp/junk.gltf"
grep -q "junk.gltf" "$tmp/stderr" || { echo "FAIL: the junk error does not name the file"; failures=$((failures + 1)); }

expect 1 "convert junk" "$bin" convert "$tmp/junk.gltf" -o "$tmp/out.glb"
[ -e "$tmp/out.glb" ] && { echo "FAIL: convert of bad input left an output file"; failures=$((failures + 1)); }

expect 1 "convert into a missing folder" "$bin" convert "$src/examples/cornell_box.gltf" -o "$tmp/no/such/dir/out.glb"
expect 1 "convert to a bad extension" "$bin" convert "$src/examples/cornell_box.gltf" -o "$tmp/out.txt"
[ -e "$tmp/out.txt" ] && { echo "FAIL: a bad extension left a file"; failures=$((failures + 1)); }

expect 0 "convert the example" "$bin" convert "$src/examples/cornell_box.gltf" -o "$tmp/out.glb"
expect 0 "inspect the converted example" "$bin" inspect "$tmp/out.glb"
ls "$tmp" | grep -q '\.tmp' && { echo "FAIL: temporary files left behind"; failures=$((failures + 1)); }

expect 0 "bake --help" "$bin" bake --help
expect 0 "bake the example" "$bin" bake "$src/examples/cornell_box.gltf" -o "$tmp/baked" \
  --texels-per-unit 16 --samples 2
for f in cornell_box.glb lightmap_0.exr report.json; do
  [ -s "$tmp/baked/$f" ] || { echo "FAIL: bake did not write $f"; failures=$((failures + 1)); }
done
expect 0 "render the baked example" "$bin" render "$tmp/baked/cornell_box.glb" -o "$tmp/view.png" --size 64x48
[ -s "$tmp/view.png" ] || { echo "FAIL: render did not write view.png"; failures=$((failures + 1)); }
grep -q 'camera "camera"' "$tmp/stderr" || { echo "FAIL: render does not say which camera it used"; failures=$((failures + 1)); }
expect 0 "render linear EXR charts" "$bin" render "$tmp/baked/cornell_box.glb" -o "$tmp/charts.exr" --size 32x32 --show charts
[ -s "$tmp/charts.exr" ] || { echo "FAIL: render did not write charts.exr"; failures=$((failures + 1)); }
expect 0 "render with auto exposure" "$bin" render "$tmp/baked/cornell_box.glb" -o "$tmp/auto.png" --size 32x32 --exposure auto
grep -q 'exposure .* (auto)' "$tmp/stderr" || { echo "FAIL: render does not log the auto exposure"; failures=$((failures + 1)); }
expect 2 "render with a bad --exposure" "$bin" render "$tmp/baked/cornell_box.glb" -o "$tmp/bad.png" --exposure bright
expect 2 "render with a bad --size" "$bin" render "$tmp/baked/cornell_box.glb" -o "$tmp/bad.png" --size 64by48
expect 2 "render to a bad extension" "$bin" render "$tmp/baked/cornell_box.glb" -o "$tmp/bad.jpg"
expect 2 "render an unknown view" "$bin" render "$tmp/baked/cornell_box.glb" -o "$tmp/bad.png" --show normals
expect 1 "render a missing file" "$bin" render "$tmp/missing.glb" -o "$tmp/bad.png"
grep -q "missing.glb" "$tmp/stderr" || { echo "FAIL: the render error does not name the file"; failures=$((failures + 1)); }
expect 1 "render an unknown camera" "$bin" render "$tmp/baked/cornell_box.glb" -o "$tmp/bad.png" --camera nope
grep -q '"camera"' "$tmp/stderr" || { echo "FAIL: the unknown-camera error does not list the cameras"; failures=$((failures + 1)); }
expect 1 "render the light map of an unbaked scene" "$bin" render "$src/examples/cornell_box.gltf" -o "$tmp/bad.png" --show lightmap
[ -e "$tmp/bad.png" ] && { echo "FAIL: a failed render left an image"; failures=$((failures + 1)); }
expect 0 "bake the baked example again with its own UVs" "$bin" bake "$tmp/baked/cornell_box.glb" \
  -o "$tmp/rebaked" --keep-uv --samples 2
cmp -s <(grep -o '"width": *[0-9]*' "$tmp/baked/report.json") \
  <(grep -o '"width": *[0-9]*' "$tmp/rebaked/report.json") ||
  { echo "FAIL: --keep-uv changed the page sizes"; failures=$((failures + 1)); }
# Two quads whose own TEXCOORD_1 are the same square: baked with --keep-uv, with a warning.
cat >"$tmp/overlap.gltf" <<'GLTF'
{"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0]}],"nodes":[{"mesh":0}],"meshes":[{"primitives":[{"attributes":{"POSITION":0,"TEXCOORD_1":2},"indices":1}]}],"accessors":[{"bufferView":0,"componentType":5126,"count":8,"type":"VEC3","min":[0,0,0],"max":[3,0,1]},{"bufferView":1,"componentType":5125,"count":12,"type":"SCALAR"},{"bufferView":2,"componentType":5126,"count":8,"type":"VEC2"}],"bufferViews":[{"buffer":0,"byteOffset":0,"byteLength":96},{"buffer":0,"byteOffset":96,"byteLength":48},{"buffer":0,"byteOffset":144,"byteLength":64}],"buffers":[{"byteLength":208,"uri":"data:application/octet-stream;base64,AAAAAAAAAAAAAAAAAACAPwAAAAAAAAAAAACAPwAAAAAAAIA/AAAAAAAAAAAAAIA/AAAAQAAAAAAAAAAAAABAQAAAAAAAAAAAAABAQAAAAAAAAIA/AAAAQAAAAAAAAIA/AAAAAAIAAAABAAAAAAAAAAMAAAACAAAABAAAAAYAAAAFAAAABAAAAAcAAAAGAAAAzczMPc3MzD1mZmY/zczMPWZmZj9mZmY/zczMPWZmZj/NzMw9zczMPWZmZj/NzMw9ZmZmP2ZmZj/NzMw9ZmZmPw=="}]}
GLTF
expect 0 "keep-uv with overlapping light-map UVs" "$bin" bake "$tmp/overlap.gltf" -o "$tmp/b7" \
  --keep-uv --samples 1 --sky 1 --quiet
grep -q "overlap.gltf: warning: TEXCOORD_1 has [1-9][0-9]* texels covered by more than one chart" \
  "$tmp/stderr" || { echo "FAIL: no warning for overlapping TEXCOORD_1"; failures=$((failures + 1)); }
grep -q "covered by more than one chart" "$tmp/b7/report.json" ||
  { echo "FAIL: the report lacks the overlap warning"; failures=$((failures + 1)); }
expect 1 "keep-uv without light-map UVs" "$bin" bake "$src/examples/cornell_box.gltf" -o "$tmp/b6" \
  --keep-uv
# Light-map formats: hdr replaces the exr of the run before; stb (through --sky) reads it back.
expect 0 "bake --format hdr --png-encoding rgbm --ao" "$bin" bake "$src/examples/cornell_box.gltf" \
  -o "$tmp/baked" --texels-per-unit 16 --samples 2 --format hdr --png-encoding rgbm --ao 0.5
for f in lightmap_0.hdr ao_0.hdr ao_0.png; do
  [ -s "$tmp/baked/$f" ] || { echo "FAIL: --format hdr --ao did not write $f"; failures=$((failures + 1)); }
done
[ -e "$tmp/baked/lightmap_0.exr" ] && { echo "FAIL: --format hdr left the stale lightmap_0.exr"; failures=$((failures + 1)); }
head -c 10 "$tmp/baked/lightmap_0.hdr" | grep -q '^#?RADIANCE' || { echo "FAIL: lightmap_0.hdr is not Radiance"; failures=$((failures + 1)); }
grep -q '"encoding": "rgbm"' "$tmp/baked/report.json" || { echo "FAIL: report.json lacks the PNG encoding"; failures=$((failures + 1)); }
expect 0 "render an rgbm bake" "$bin" render "$tmp/baked/cornell_box.glb" -o "$tmp/rgbm.png" --size 32x32
expect 0 "lightmap_0.hdr reads back as a sky" "$bin" bake "$src/examples/cornell_box.gltf" \
  -o "$tmp/b4" --texels-per-unit 4 --samples 1 --bounces 0 --sky "$tmp/baked/lightmap_0.hdr"
expect 0 "bake --format both --png-encoding srgb" "$bin" bake "$src/examples/cornell_box.gltf" \
  -o "$tmp/baked" --texels-per-unit 16 --samples 2 --format both --png-encoding srgb
for f in lightmap_0.exr lightmap_0.hdr; do
  [ -s "$tmp/baked/$f" ] || { echo "FAIL: --format both did not write $f"; failures=$((failures + 1)); }
done
for f in ao_0.hdr ao_0.png; do
  [ -e "$tmp/baked/$f" ] && { echo "FAIL: a bake without --ao left the stale $f"; failures=$((failures + 1)); }
done
expect 2 "bake --png-encoding bogus" "$bin" bake "$src/examples/cornell_box.gltf" -o "$tmp/b5" --png-encoding bogus
grep -q -- "--png-encoding" "$tmp/stderr" || { echo "FAIL: the --png-encoding error does not name the option"; failures=$((failures + 1)); }
expect 2 "bake --format bogus" "$bin" bake "$src/examples/cornell_box.gltf" -o "$tmp/b5" --format tiff
grep -q -- "--format" "$tmp/stderr" || { echo "FAIL: the --format error does not name the option"; failures=$((failures + 1)); }
[ -e "$tmp/b5" ] && { echo "FAIL: a bad flag created the output folder"; failures=$((failures + 1)); }
expect 2 "bake with zero samples" "$bin" bake "$src/examples/cornell_box.gltf" -o "$tmp/b2" --samples 0
grep -q '"post"' "$tmp/baked/report.json" || { echo "FAIL: report.json lacks the post figures"; failures=$((failures + 1)); }
expect 2 "bake with a back-face tolerance above 1" "$bin" bake "$src/examples/cornell_box.gltf" -o "$tmp/b4" --backface-tolerance 1.5
expect 2 "bake with --denoise neither on nor off" "$bin" bake "$src/examples/cornell_box.gltf" -o "$tmp/b4" --denoise maybe
expect 0 "bake without clean-up steps" "$bin" bake "$src/examples/cornell_box.gltf" -o "$tmp/b5" \
  --texels-per-unit 8 --samples 1 --denoise off --no-stitch --no-unocclude --backface-tolerance 0.3
expect 0 "bake --supersample 2" "$bin" bake "$src/examples/cornell_box.gltf" -o "$tmp/b7" \
  --texels-per-unit 8 --samples 3 --bounces 1 --supersample 2
grep -q '"supersample": 2' "$tmp/b7/report.json" || { echo "FAIL: report.json lacks the supersample"; failures=$((failures + 1)); }
grep -q '"samples": 4' "$tmp/b7/report.json" || { echo "FAIL: --samples 3 was not rounded up to 4 for --supersample 2"; failures=$((failures + 1)); }
grep -q "rounded up" "$tmp/stderr" || { echo "FAIL: no note that --samples was rounded up"; failures=$((failures + 1)); }
expect 2 "bake --supersample 0" "$bin" bake "$src/examples/cornell_box.gltf" -o "$tmp/b8" --supersample 0
expect 2 "bake --supersample 9" "$bin" bake "$src/examples/cornell_box.gltf" -o "$tmp/b8" --supersample 9
expect 2 "bake --supersample two" "$bin" bake "$src/examples/cornell_box.gltf" -o "$tmp/b8" --supersample two
grep -q -- "--supersample" "$tmp/stderr" || { echo "FAIL: the --supersample error does not name the option"; failures=$((failures + 1)); }
# --sky: what looks like a number must be a plain, finite, non-negative decimal (a usage
# error, not "file not found"); anything else is a Radiance file, checked before it is decoded.
for value in -1 nan inf 1e39 0x10; do
  expect 2 "bake --sky $value" "$bin" bake "$src/examples/cornell_box.gltf" -o "$tmp/b9" --sky "$value"
  grep -q "not a finite non-negative" "$tmp/stderr" || { echo "FAIL: --sky $value: no finite non-negative number message"; failures=$((failures + 1)); }
done
expect 2 "bake --sky 1 nan 1" "$bin" bake "$src/examples/cornell_box.gltf" -o "$tmp/b9" --sky 1 nan 1
expect 0 "bake --sky .5" "$bin" bake "$src/examples/cornell_box.gltf" -o "$tmp/b9" \
  --texels-per-unit 4 --samples 1 --bounces 0 --sky .5
# 64 wide, then the first 15 bytes of a run-length row: stb_image looped forever on it.
printf '#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 32 +X 64\n\002\002\000\100\100abcdefghij' >"$tmp/rle_trunc.hdr"
expect 1 "bake --sky with a truncated run-length .hdr, promptly" timeout 20 "$bin" bake \
  "$src/examples/cornell_box.gltf" -o "$tmp/b9" --texels-per-unit 4 --samples 1 --sky "$tmp/rle_trunc.hdr"
grep -q "rle_trunc.hdr: truncated/corrupt Radiance HDR" "$tmp/stderr" || { echo "FAIL: the truncated .hdr error does not say so"; failures=$((failures + 1)); }
printf '#?RADIANCE\n\n-Y 8000 +X 16000\n\002\002\076\200\200' >"$tmp/big_dims.hdr"
expect 1 "bake --sky declaring 16000 x 8000 in 40 bytes, promptly" timeout 20 "$bin" bake \
  "$src/examples/cornell_box.gltf" -o "$tmp/b9" --texels-per-unit 4 --samples 1 --sky "$tmp/big_dims.hdr"
grep -q "big_dims.hdr: truncated/corrupt Radiance HDR" "$tmp/stderr" || { echo "FAIL: the 16000 x 8000 .hdr error does not say truncated"; failures=$((failures + 1)); }
cp "$tmp/rgbm.png" "$tmp/png.hdr"
expect 1 "bake --sky with a PNG named .hdr" "$bin" bake "$src/examples/cornell_box.gltf" -o "$tmp/b9" --sky "$tmp/png.hdr"
grep -q "png.hdr: not a Radiance HDR file" "$tmp/stderr" || { echo "FAIL: a PNG named .hdr is not refused as not Radiance"; failures=$((failures + 1)); }
expect 1 "bake junk" "$bin" bake "$tmp/junk.gltf" -o "$tmp/b3"
[ -e "$tmp/b3/junk.glb" ] && { echo "FAIL: bake of bad input left a scene"; failures=$((failures + 1)); }

echo "$passed passed, $failures failed"
[ "$failures" -eq 0 ]
