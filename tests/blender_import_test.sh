#!/usr/bin/env bash
# tools/blender/lightbake_gltf.py in Debian's Blender: bakes the bundled Cornell box once per
# 8-bit encoding, imports each bake through the add-on, checks the wiring of every material and
# that a Cycles render of the file's camera matches `lightbake render` of it (mean luminance
# within 2%; tests/blender_render_check.py prints the per-pixel figures).
#
# usage: tests/blender_import_test.sh <lightbake> <source-dir>
# Skipped (exit 77, ctest SKIP_RETURN_CODE) when blender or python3-numpy (which Blender's glTF
# importer needs) is absent: Blender is a peer, installed on demand by benchmarks, never needed by
# tests. LIGHTBAKE_INSTALL_BLENDER=1 installs both first (apt-get, as root).
set -euo pipefail
lightbake=$1
repo=$2

if [ "${LIGHTBAKE_INSTALL_BLENDER:-0}" = 1 ] && ! command -v blender >/dev/null 2>&1; then
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends blender python3-numpy
fi
if ! command -v blender >/dev/null 2>&1; then
  echo "SKIPPED: blender not found (apt-get install blender python3-numpy, or LIGHTBAKE_INSTALL_BLENDER=1)"
  exit 77
fi
if ! /usr/bin/python3 -c "import numpy" >/dev/null 2>&1; then  # the Python Blender embeds
  echo "SKIPPED: python3-numpy not found (Blender's glTF importer needs it)"
  exit 77
fi

work=$(mktemp -d /tmp/lightbake_blender_XXXXXX)
trap 'rm -rf "$work"' EXIT
status=0
for encoding in linear srgb rgbm; do
  out="$work/$encoding"
  "$lightbake" bake "$repo/examples/cornell_box.gltf" -o "$out" --texels-per-unit 32 --samples 32 \
    --png-encoding "$encoding" --quiet >/dev/null
  "$lightbake" render "$out/cornell_box.glb" -o "$out/lightbake.exr" --size 96x96 >/dev/null
  if ! blender -b --factory-startup --python "$repo/tests/blender_render_check.py" -- \
    "$repo" "$out/cornell_box.glb" "$out/lightbake.exr" 96 96 "$encoding" >"$out/blender.log" 2>&1; then
    status=1
  fi
  grep -E "^blender-check|^lightbake:|Error" "$out/blender.log" || true
done

# A file without light maps imports as it is, and the command line says why it looks unlit.
"$lightbake" unwrap "$repo/examples/cornell_box.gltf" -o "$work/unwrapped" --quiet >/dev/null 2>&1 ||
  "$lightbake" unwrap "$repo/examples/cornell_box.gltf" -o "$work/unwrapped" >/dev/null
message=$(blender -b --factory-startup --python "$repo/tools/blender/lightbake_gltf.py" -- \
  "$work/unwrapped/cornell_box.glb" --clear 2>&1 | grep "^lightbake:" || true)
echo "$message"
if ! grep -q "no material has a light map" <<<"$message"; then
  echo "FAILED: no 'no material has a light map' message for an unbaked file"
  status=1
fi
# A missing file is an error naming it, with a non-zero exit.
if blender -b --factory-startup --python "$repo/tools/blender/lightbake_gltf.py" -- \
  "$work/missing.glb" --clear >"$work/missing.log" 2>&1; then
  echo "FAILED: a missing file exits 0"
  status=1
fi
grep "^lightbake:" "$work/missing.log"
grep -q "missing.glb: no such file" "$work/missing.log" || { echo "FAILED: the missing file is not named"; status=1; }
exit $status
