#!/usr/bin/env bash
# Writes glTF files with the exporter and checks them with the Khronos glTF-Validator.
# usage: tests/validate_exports.sh <build-dir> <source-dir> <lightbake> [<export_samples>]
set -euo pipefail
build=$1
src=$2
lightbake=$3
samples=${4:-}
out="$build/validated"
rm -rf "$out"
mkdir -p "$out"
"$lightbake" convert "$src/examples/cornell_box.gltf" -o "$out/cornell_box.glb"
"$lightbake" convert "$src/examples/cornell_box.gltf" -o "$out/cornell_box.gltf"
for mode in axis charts; do
  "$lightbake" unwrap "$src/examples/cornell_box.gltf" -o "$out/unwrap_$mode" --unwrap "$mode" \
    --texels-per-unit 64 2>/dev/null
done
"$lightbake" bake "$src/examples/cornell_box.gltf" -o "$out/bake" --texels-per-unit 32 --samples 4 \
  2>/dev/null
for encoding in srgb rgbm; do
  "$lightbake" bake "$src/examples/cornell_box.gltf" -o "$out/bake_$encoding" --texels-per-unit 16 \
    --samples 2 --png-encoding "$encoding" 2>/dev/null
done
# Walls modelled facing out, double-sided, each side baked on its own (a second, back-facing
# primitive per wall).
python3 "$src/examples/make_cornell_box.py" "$out/sources_outward.gltf" --outward-walls >/dev/null
"$lightbake" bake "$out/sources_outward.gltf" -o "$out/bake_both" --texels-per-unit 16 \
  --samples 2 --double-sided both 2>/dev/null
rm -f "$out/sources_outward.gltf" "$out/sources_outward.bin"
if [ -n "$samples" ]; then "$samples" "$out"; fi
# Sources named broken_* are broken on purpose (their exports must not be).
files=$(find "$out" \( -name '*.glb' -o -name '*.gltf' \) -not -path "$out/sources/broken_*" | sort)
exec "$src/tests/run_validator.sh" "$build" $files
