#!/usr/bin/env bash
# Runs every file under the given folders once through a fuzz target (the fuzz_replay_* ctest
# tests): the regressions of fuzz/regressions/<target>/ and the seeds. Fails on the first crash,
# sanitizer report or leak, naming the file.
# usage: fuzz/replay.sh <fuzz-target> <folder>...
set -euo pipefail
target=$1
shift
files=()
for dir in "$@"; do
  [ -d "$dir" ] || continue
  while IFS= read -r -d '' f; do files+=("$f"); done < <(find "$dir" -type f ! -name stamp -print0 | sort -z)
done
if [ ${#files[@]} -eq 0 ]; then
  echo "replay: no inputs under $*"
  exit 0
fi
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1}
# With file arguments libFuzzer runs each once ("Running: FILE") and does not fuzz.
exec "$target" -timeout=60 -rss_limit_mb=4096 "${files[@]}"
