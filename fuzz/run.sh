#!/usr/bin/env bash
# Runs fuzz targets for a while each (make fuzz): every target starts from its seeds
# (make_seeds) and its corpus of earlier runs, with its dictionary, a few at a time. Fails when
# any target found a crash, a sanitizer report, a leak, a timeout or an out-of-memory, and
# prints where its reproducer was kept.
# usage: fuzz/run.sh BUILD_DIR SECONDS JOBS [TARGET...]   (default: every target)
#   BUILD_DIR/fuzz/corpus/<target>/     inputs that reached new coverage (kept between runs)
#   BUILD_DIR/fuzz/artifacts/<target>/  crash-*, leak-*, timeout-*, oom-* reproducers
#   BUILD_DIR/fuzz/logs/<target>.log    libFuzzer's output
# Extra libFuzzer flags: FUZZ_FLAGS="-use_value_profile=1".
# FUZZ_KNOWN_OOMS="image ...": targets whose out-of-memory findings are known and open
# (an open fix): such a finding is printed with its reproducer but does not fail the run.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
build=$(cd "$1" && pwd)
seconds=$2
jobs=$3
shift 3
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=(gltf glb obj hdr image)

# The largest input each target is given: room for the seeds and a little more; larger inputs
# make no new paths, only slower runs.
max_len() {
  case $1 in
    gltf | glb) echo 65536 ;;
    obj) echo 32768 ;;
    hdr | image) echo 16384 ;;
  esac
}

run_one() {
  local t=$1
  local corpus="$build/fuzz/corpus/$t" artifacts="$build/fuzz/artifacts/$t"
  local log="$build/fuzz/logs/$t.log" dict="$build/fuzz/dicts/$t.dict"
  mkdir -p "$corpus" "$artifacts" "$(dirname "$log")" "$(dirname "$dict")"
  cat "$here/$t.dict" >"$dict"
  [ "$t" = glb ] && cat "$here/gltf.dict" >>"$dict"
  local status=0
  # -rss_limit_mb / -malloc_limit_mb: a loader that holds 2 GiB, or asks for 512 MiB at once, for
  # an input of at most 64 KiB lets a declared size decide its memory (an OOM finding).
  # -timeout: seconds for one input.
  # shellcheck disable=SC2086
  ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1} \
  UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1} \
    "$build/fuzz/fuzz_$t" -max_total_time="$seconds" -rss_limit_mb=2048 -malloc_limit_mb=512 \
    -timeout=10 -max_len="$(max_len "$t")" -dict="$dict" -artifact_prefix="$artifacts/" \
    -print_final_stats=1 ${FUZZ_FLAGS:-} "$corpus" "$build/fuzz/seeds/$t" >"$log" 2>&1 ||
    status=$?
  local stats
  stats=$(grep -E "^#[0-9]+.*(DONE|cov:)" "$log" | tail -1 || true)
  if [ $status -eq 0 ]; then
    echo "fuzz_$t: ok, ${seconds}s: $stats"
  elif [[ " ${FUZZ_KNOWN_OOMS:-} " == *" $t "* ]] && grep -q "ERROR: libFuzzer: out-of-memory" "$log"; then
    echo "fuzz_$t: stopped at a known out-of-memory (FUZZ_KNOWN_OOMS): $stats"
    grep -E "ERROR: libFuzzer: out-of-memory|Test unit written to" "$log" | sed 's/^/  /'
    status=0
  else
    echo "fuzz_$t: FAILED (exit $status); log $log"
    grep -E "ERROR: |SUMMARY: |Test unit written to|==[0-9]+== ?ERROR" "$log" | head -20 | sed 's/^/  /'
  fi
  return $status
}

failed=0
running=0
for t in "${targets[@]}"; do
  if [ $running -ge "$jobs" ]; then
    wait -n || failed=1
    running=$((running - 1))
  fi
  run_one "$t" &
  running=$((running + 1))
done
while [ $running -gt 0 ]; do
  wait -n || failed=1
  running=$((running - 1))
done
if [ $failed -ne 0 ]; then
  echo "fuzz: findings (reproducers):"
  find "$build/fuzz/artifacts" -type f | sort | sed 's/^/  /'
  exit 1
fi
echo "fuzz: passed (${#targets[@]} targets, ${seconds}s each)"
