#!/usr/bin/env bash
# Run the Khronos glTF-Validator on glTF/GLB files.
#
# usage: tests/run_validator.sh <build-dir> <file.glb|.gltf>...
#
# Installs the npm package gltf-validator into <build-dir>/gltf-validator the
# first time (later runs reuse it), then runs tests/validate_gltf.mjs on the
# files.  Exit status: 0 all files valid (warnings allowed), 1 a file has
# errors or the install failed, 2 usage error, 77 node/npm missing (ctest:
# SKIP_RETURN_CODE 77).
set -u

if [ "$#" -lt 2 ]; then
  echo "usage: $0 <build-dir> <file.glb|.gltf>..." >&2
  exit 2
fi

if ! command -v node >/dev/null 2>&1 || ! command -v npm >/dev/null 2>&1; then
  echo "SKIPPED: node/npm not found, glTF-Validator not run"
  exit 77
fi

script_dir=$(cd "$(dirname "$0")" && pwd)
build_dir=$1
shift
prefix="$build_dir/gltf-validator"
# Pinned so that a validator release cannot change what passes.
validator_version=2.0.0-dev.3.10

if [ ! -f "$prefix/node_modules/gltf-validator/package.json" ]; then
  mkdir -p "$prefix" || { echo "cannot create $prefix" >&2; exit 1; }
  echo "installing gltf-validator into $prefix"
  log="$prefix/npm-install.log"
  if ! npm install --no-audit --no-fund --prefix "$prefix" "gltf-validator@$validator_version" >"$log" 2>&1 \
      || [ ! -f "$prefix/node_modules/gltf-validator/package.json" ]; then
    echo "npm install of gltf-validator failed (log: $log):" >&2
    tail -n 20 "$log" >&2
    exit 1
  fi
fi

exec node "$script_dir/validate_gltf.mjs" "$prefix" "$@"
