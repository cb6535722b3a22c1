#!/usr/bin/env bash
# The CLI's contract: exit 0 on success, 1 on bad input (message names the file), 2 on bad
# usage; no output file when the input is bad. Exit 3 (an internal error) needs a bug to reach:
# tests/cli_exit_test.cpp asserts it on the function that maps exceptions to exit codes.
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
# Directional light maps and per-object flags (README "Directional light maps", "Per-object bake
# flags").
expect 0 "bake --directional sh" "$bin" bake "$src/examples/cornell_box.gltf" -o "$tmp/sh" \
  --texels-per-unit 16 --samples 2 --directional sh --exclude tall_block,short_block
for f in cornell_box.glb lightmap_0.exr directional_0.exr report.json; do
  [ -s "$tmp/sh/$f" ] || { echo "FAIL: bake --directional sh did not write $f"; failures=$((failures + 1)); }
done
grep -q '"withLightmap": 4' "$tmp/sh/report.json" ||
  { echo "FAIL: report.json does not say 4 instances (walls 3, light) got light maps"; failures=$((failures + 1)); }
expect 2 "bake --directional with a bad mode" "$bin" bake "$src/examples/cornell_box.gltf" -o "$tmp/bad" --directional l2
expect 1 "bake --exclude of a node that is not there" "$bin" bake "$src/examples/cornell_box.gltf" -o "$tmp/bad" --exclude nothing
grep -q -- "--exclude nothing" "$tmp/stderr" || { echo "FAIL: the --exclude error does not name it"; failures=$((failures + 1)); }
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
# render --reference and compare: the path-traced view against the light-map render.
expect 0 "render --reference" "$bin" render "$tmp/baked/cornell_box.glb" -o "$tmp/ref.exr" --size 32x32 --reference --samples 8
expect 0 "render the light map for compare" "$bin" render "$tmp/baked/cornell_box.glb" -o "$tmp/lm.exr" --size 32x32
expect 0 "compare two renders" "$bin" compare "$tmp/lm.exr" "$tmp/ref.exr" -o "$tmp/heat.png" --json
grep -q '"relative_rmse"' "$tmp/stdout" || { echo "FAIL: compare --json lacks relative_rmse"; failures=$((failures + 1)); }
[ -s "$tmp/heat.png" ] || { echo "FAIL: compare did not write the heat map"; failures=$((failures + 1)); }
expect 2 "render --samples without --reference" "$bin" render "$tmp/baked/cornell_box.glb" -o "$tmp/bad.png" --samples 8
expect 2 "render --reference of another view" "$bin" render "$tmp/baked/cornell_box.glb" -o "$tmp/bad.png" --reference --show albedo
expect 1 "compare images of different sizes" "$bin" compare "$tmp/lm.exr" "$tmp/view.png"
grep -q "lm.exr (32x32, 4 channels) and .*view.png (64x48, 3 channels)" "$tmp/stderr" || { echo "FAIL: compare: the size error does not name both files"; failures=$((failures + 1)); }
expect 1 "compare a missing file" "$bin" compare "$tmp/lm.exr" "$tmp/missing.exr"
grep -q "missing.exr" "$tmp/stderr" || { echo "FAIL: compare: the error does not name the missing file"; failures=$((failures + 1)); }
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
expect 2 "bake --double-sided sideways" "$bin" bake "$src/examples/cornell_box.gltf" -o "$tmp/b5" \
  --double-sided sideways
grep -q -- "--double-sided" "$tmp/stderr" || { echo "FAIL: the --double-sided error does not name the option"; failures=$((failures + 1)); }
expect 0 "bake --double-sided front" "$bin" bake "$src/examples/cornell_box.gltf" -o "$tmp/b6" \
  --texels-per-unit 8 --samples 1 --double-sided front
grep -q '"doubleSided": "front"' "$tmp/b6/report.json" ||
  { echo "FAIL: report.json lacks settings.bake.doubleSided front"; failures=$((failures + 1)); }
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
# The bounces used: as given, or "unbounded" (the default) with the cap, and what they cost.
grep -q '"bounces": 1' "$tmp/b7/report.json" || { echo "FAIL: report.json lacks --bounces 1"; failures=$((failures + 1)); }
grep -q '"bounceCap": 1' "$tmp/b7/report.json" || { echo "FAIL: report.json lacks the cap of --bounces 1"; failures=$((failures + 1)); }
grep -q '"bounces": "unbounded"' "$tmp/baked/report.json" || { echo "FAIL: the default bake's report.json does not say its bounces are unbounded"; failures=$((failures + 1)); }
grep -q '"bounceCap": 128' "$tmp/baked/report.json" || { echo "FAIL: the default bake's report.json lacks its cap"; failures=$((failures + 1)); }
grep -q '"raysPerPath"' "$tmp/baked/report.json" || { echo "FAIL: report.json lacks raysPerPath"; failures=$((failures + 1)); }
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
expect 2 "bake --sky 1 1 (two values)" "$bin" bake "$src/examples/cornell_box.gltf" -o "$tmp/b9" --sky 1 1
expect 0 "bake --sky .5" "$bin" bake "$src/examples/cornell_box.gltf" -o "$tmp/b9" \
  --texels-per-unit 4 --samples 1 --bounces 0 --sky .5
# 64 wide, then the first 15 bytes of a run-length row: stb_image alone would loop forever on it.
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


fail() {  # fail <message>
  echo "FAIL: $1"
  failures=$((failures + 1))
}
cb="$src/examples/cornell_box.gltf"

# Floating-point options refuse nan and inf (1e39 is inf as a float) as usage errors, with a
# message that names the option; an inf light radius would abort inside Embree.
for case in "--light-radius 1e39" "--light-radius nan" "--light-radius inf" "--sun-angle nan" \
  "--time-budget nan" "--time-budget inf" "--ao nan" "--ao inf" "--texels-per-unit nan" \
  "--texels-per-unit inf" "--backface-tolerance nan"; do
  # shellcheck disable=SC2086
  expect 2 "bake $case" "$bin" bake "$cb" -o "$tmp/nf" --samples 1 $case
  grep -q -- "${case%% *}.*finite" "$tmp/stderr" || fail "bake $case: no message that it must be finite"
done
expect 2 "unwrap --texels-per-unit nan" "$bin" unwrap "$cb" -o "$tmp/nf" --texels-per-unit nan
[ -e "$tmp/nf" ] && fail "a non-finite option created the output folder"

# Range messages say what is allowed, in words, not "0 to 1797693134862315...".
for case in "--samples 0" "--threads -1" "--padding -1" "--max-pages 0" "--ao 0" "--ao -1" \
  "--time-budget 0" "--texels-per-unit 0" "--texels-per-unit -1" "--bounces -1" \
  "--supersample 9" "--max-size 7" "--max-size 20000" "--sun-angle 91" "--samples 1.5"; do
  # shellcheck disable=SC2086
  expect 2 "bake $case" "$bin" bake "$cb" -o "$tmp/nf" $case
  grep -q -- "^${case%% *}: must be" "$tmp/stderr" || fail "bake $case: no readable message"
  grep -q '[0-9]\{12\}' "$tmp/stderr" && fail "bake $case: the message prints a huge number"
done
expect 2 "bake --samples 0 message" "$bin" bake "$cb" -o "$tmp/nf" --samples 0
grep -q -- "--samples: must be a whole number of at least 1" "$tmp/stderr" || fail "--samples 0: message"
expect 2 "render --threads -1" "$bin" render "$tmp/baked/cornell_box.glb" -o "$tmp/bad.png" --threads -1
grep -q -- "--threads: must be a whole number of at least 0" "$tmp/stderr" || fail "render --threads -1: message"
expect 2 "render --exposure 1000" "$bin" render "$tmp/baked/cornell_box.glb" -o "$tmp/bad.png" --exposure 1000
grep -q -- "-64 to 64" "$tmp/stderr" || fail "--exposure 1000: the message does not give the range"

# An output that is the input (also through another path or a link) is refused, writing nothing.
mkdir -p "$tmp/same"
expect 0 "convert into same/" "$bin" convert "$cb" -o "$tmp/same/cb.glb"
cp "$tmp/same/cb.glb" "$tmp/cb.orig"
expect 1 "bake same/cb.glb -o same" "$bin" bake "$tmp/same/cb.glb" -o "$tmp/same" --samples 1
grep -q "would overwrite the input" "$tmp/stderr" || fail "bake over its input: no clear message"
cmp -s "$tmp/same/cb.glb" "$tmp/cb.orig" || fail "bake overwrote its input"
[ "$(ls "$tmp/same")" = "cb.glb" ] || fail "bake over its input wrote files: $(ls "$tmp/same")"
expect 1 "convert X.glb -o X.glb via ../" "$bin" convert "$tmp/same/cb.glb" -o "$tmp/same/../same/cb.glb"
ln -s "$tmp/same/cb.glb" "$tmp/link.glb"
expect 1 "convert onto a link to the input" "$bin" convert "$tmp/same/cb.glb" -o "$tmp/link.glb"
cmp -s "$tmp/same/cb.glb" "$tmp/cb.orig" || fail "convert overwrote its input through a link"
mkdir -p "$tmp/sep"
expect 0 "convert to .gltf + .bin" "$bin" convert "$cb" -o "$tmp/sep/a.gltf"
cp "$tmp/sep/a.gltf" "$tmp/sep/a.orig"
cp "$tmp/sep/a.bin" "$tmp/sep/bin.orig"
expect 1 "convert X.gltf -o X.gltf" "$bin" convert "$tmp/sep/a.gltf" -o "$tmp/sep/a.gltf"
cmp -s "$tmp/sep/a.gltf" "$tmp/sep/a.orig" || fail "convert overwrote its input .gltf"
mv "$tmp/sep/a.gltf" "$tmp/sep/b.gltf"  # still reads a.bin
expect 1 "convert onto the input's .bin" "$bin" convert "$tmp/sep/b.gltf" -o "$tmp/sep/a.gltf"
cmp -s "$tmp/sep/a.bin" "$tmp/sep/bin.orig" || fail "convert overwrote its input's .bin"
[ -e "$tmp/sep/a.gltf" ] && fail "convert onto the input's .bin wrote a.gltf"

# A bake's outputs appear as a set: a folder in the way of report.json fails the run before any
# file is renamed into place, and a file the set cannot finish (too large, as on a full disk)
# leaves an existing folder as it was and removes a folder the run created.
mkdir -p "$tmp/blk/report.json"
expect 1 "bake with a folder in the way of report.json" "$bin" bake "$cb" -o "$tmp/blk" --samples 1
grep -q "report.json" "$tmp/stderr" || fail "the blocked bake does not name report.json"
[ "$(ls -A "$tmp/blk")" = "report.json" ] || fail "the blocked bake left files: $(ls -A "$tmp/blk")"
expect 0 "bake into keep/" "$bin" bake "$cb" -o "$tmp/keep" --samples 1 --format hdr
(cd "$tmp/keep" && md5sum ./* >"$tmp/keep.md5")
limited() { (trap '' XFSZ; ulimit -f "$1"; shift; exec "$@"); }  # writes past $1 KiB fail (EFBIG)
expect 1 "bake into keep/ that cannot write the .glb" limited 8 "$bin" bake "$cb" -o "$tmp/keep" --samples 2 --ao 0.5
(cd "$tmp/keep" && md5sum -c --quiet "$tmp/keep.md5") >/dev/null 2>&1 || fail "a failed bake changed keep/"
[ "$(ls -A "$tmp/keep" | wc -l)" -eq 3 ] || fail "a failed bake left files in keep/: $(ls -A "$tmp/keep")"
expect 1 "bake into a new folder that cannot write the .glb" limited 8 "$bin" bake "$cb" -o "$tmp/new/sub" --samples 1
[ -e "$tmp/new" ] && fail "a failed bake left the folder it created"
expect 1 "unwrap into a new folder that cannot write the .glb" limited 1 "$bin" unwrap "$cb" -o "$tmp/new2"
[ -e "$tmp/new2" ] && fail "a failed unwrap left the folder it created"

# --max-pages names the input and a density at which a rerun fits.
expect 1 "bake that needs more pages" "$bin" bake "$cb" -o "$tmp/mp" --texels-per-unit 64 --max-size 16 --max-pages 1 --samples 1
grep -q "cornell_box.gltf" "$tmp/stderr" || fail "the --max-pages error does not name the file"
fits=$(sed -n 's/.*--texels-per-unit \([0-9.e+-]*\) fits.*/\1/p' "$tmp/stderr")
if [ -z "$fits" ]; then
  fail "the --max-pages error names no density"
else
  expect 0 "bake at the suggested density $fits" "$bin" bake "$cb" -o "$tmp/mp" --texels-per-unit "$fits" --max-size 16 --max-pages 1 --samples 1
fi

# Page sizes: a --max-size that is not a power of two is said to shrink; --max-size and --padding
# that leave no room are a usage error that says what to change.
expect 0 "bake --max-size 100" "$bin" bake "$cb" -o "$tmp/ms" --max-size 100 --samples 1
grep -q "max-size 100 is not a power of two.* 64 texels" "$tmp/stderr" || fail "--max-size 100: no warning that pages are 64"
expect 2 "bake --max-size 8 with the default padding" "$bin" bake "$cb" -o "$tmp/ms8" --max-size 8
grep -q -- "--max-size 16 or more, or --padding 1 or less" "$tmp/stderr" || fail "--max-size 8: the message does not say what to change"
[ -e "$tmp/ms8" ] && fail "--max-size 8 created the output folder"
expect 2 "unwrap --max-size 9 (pages of 8)" "$bin" unwrap "$cb" -o "$tmp/ms8" --max-size 9
grep -q "warning: --max-size 9 is not a power of two" "$tmp/stderr" || fail "--max-size 9: the shrinking is not said before the refusal"
grep -q "error: --padding 2 does not fit pages of 8 texels" "$tmp/stderr" || fail "--max-size 9: the refusal does not name --padding"
expect 0 "bake --max-size 8 --padding 1" "$bin" bake "$cb" -o "$tmp/ms8" --max-size 8 --padding 1 --texels-per-unit 4 --samples 1
expect 0 "bake --max-size 9 --no-pow2" "$bin" bake "$cb" -o "$tmp/ms9" --max-size 9 --no-pow2 --texels-per-unit 4 --samples 1
# The last page's shape: --max-aspect below 1 is a usage error naming the flag; at 1 the page
# of a --no-pow2 unwrap is square.
expect 2 "unwrap --max-aspect 0.5" "$bin" unwrap "$cb" -o "$tmp/ma" --max-aspect 0.5
grep -q -- "--max-aspect 0.5 is out of range" "$tmp/stderr" || fail "--max-aspect 0.5: the refusal does not name --max-aspect"
expect 0 "unwrap --no-pow2 --max-aspect 1" "$bin" unwrap "$cb" -o "$tmp/ma" --no-pow2 --max-aspect 1
python3 -c "import json,sys; p=json.load(open(sys.argv[1]))['pages'][0]; sys.exit(p['width'] != p['height'])" \
  "$tmp/ma/report.json" || fail "--max-aspect 1: the page is not square"

# Memory budgets: a bake whose texels cannot fit in --memory-limit is refused before the unwrap,
# naming a density that fits; a size that is not one is a usage error.
expect 2 "--memory-limit that is not a size" "$bin" inspect "$cb" --memory-limit 5Q
expect 1 "bake past --memory-limit" "$bin" bake "$cb" -o "$tmp/mem" --memory-limit 64M --texels-per-unit 2000 --samples 1
grep -q "past the memory limit of 64.0 MiB (--memory-limit)" "$tmp/stderr" || fail "--memory-limit: the refusal does not name the limit"
[ -e "$tmp/mem" ] && fail "a bake refused for memory created the output folder"
fits=$(sed -n 's/.*--texels-per-unit \([0-9.e+-]*\) fits.*/\1/p' "$tmp/stderr")
if [ -z "$fits" ]; then
  fail "the --memory-limit refusal names no density"
else
  expect 0 "bake at the density that fits in 64M, $fits" "$bin" bake "$cb" -o "$tmp/mem" --memory-limit 64M --texels-per-unit "$fits" --samples 1
fi

echo "$passed passed, $failures failed"
[ "$failures" -eq 0 ]
