#!/usr/bin/env bash
# Interrupts and unwritable folders leave nothing behind: SIGINT / SIGTERM mid-bake exit 130 /
# 143 with a message and leave the output folder as it was (a new one not created, an earlier
# complete set untouched); temporaries of a dead run are removed by the next run; a folder that
# cannot be written is refused before the bake.
# usage: tests/interrupt_test.sh <lightbake-binary> <source-dir>
set -u
bin=$1
src=$2
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
failures=0
scene="$src/examples/cornell_box.gltf"
# Large enough that the bake takes a few seconds in passes of 8 samples each.
slow=(--texels-per-unit 256 --samples 64)

fail() {
  echo "FAIL: $*"
  failures=$((failures + 1))
}

# A listing of a folder with each file's checksum, to compare before and after.
snapshot() {
  (cd "$1" && find . -type f | sort | xargs -r sha256sum)
}

# interrupt <signal> <output folder>: starts a bake, waits for its first pass, signals it;
# leaves the exit code in $code and the messages in $tmp/stderr.
interrupt() {
  local signal=$1 out=$2
  "$bin" bake "$scene" -o "$out" "${slow[@]}" 2>"$tmp/stderr" &
  local pid=$!
  for _ in $(seq 600); do
    grep -q '^baking:' "$tmp/stderr" && break
    sleep 0.05
  done
  grep -q '^baking:' "$tmp/stderr" || fail "$signal: the bake never reported a pass"
  kill "-$signal" "$pid"
  wait "$pid"
  code=$?
}

for case in INT:130:SIGINT TERM:143:SIGTERM; do
  IFS=: read -r signal want name <<<"$case"
  # Into a new folder: it is not created.
  interrupt "$signal" "$tmp/new_$signal"
  [ "$code" -eq "$want" ] || fail "$name into a new folder: exit $code, expected $want"
  grep -q "lightbake: interrupted ($name): nothing written" "$tmp/stderr" ||
    fail "$name: no message saying the run was interrupted"
  [ -e "$tmp/new_$signal" ] && fail "$name left the new output folder: $(ls -A "$tmp/new_$signal")"
done

# Over a complete earlier set: every file as it was, nothing added.
"$bin" bake "$scene" -o "$tmp/set" --texels-per-unit 16 --samples 2 --quiet 2>"$tmp/stderr" ||
  fail "the first bake failed: $(cat "$tmp/stderr")"
before=$(snapshot "$tmp/set")
for case in INT:130 TERM:143; do
  IFS=: read -r signal want <<<"$case"
  interrupt "$signal" "$tmp/set"
  [ "$code" -eq "$want" ] || fail "SIG$signal over a set: exit $code, expected $want"
  [ "$(snapshot "$tmp/set")" = "$before" ] ||
    fail "SIG$signal changed the earlier set: $(ls -A "$tmp/set")"
done

# A temporary of a process that no longer runs is removed; one of a running process, and names
# that only look like temporaries, are kept.
sh -c 'exit 0' &
dead=$!
wait "$dead"
mkdir -p "$tmp/stale"
touch "$tmp/stale/x.glb.tmp$dead" "$tmp/stale/report.json.tmp$$" "$tmp/stale/notes.tmp12a" \
  "$tmp/stale/x.tmp"
"$bin" bake "$scene" -o "$tmp/stale" --texels-per-unit 16 --samples 2 --quiet 2>"$tmp/stderr" ||
  fail "the bake over stale temporaries failed: $(cat "$tmp/stderr")"
[ -e "$tmp/stale/x.glb.tmp$dead" ] && fail "the dead run's temporary was not removed"
grep -q "removed .*x.glb.tmp$dead" "$tmp/stderr" || fail "the removal is not said"
for kept in "report.json.tmp$$" notes.tmp12a x.tmp; do
  [ -e "$tmp/stale/$kept" ] || fail "$kept was removed"
done
[ -s "$tmp/stale/cornell_box.glb" ] || fail "the bake over stale temporaries wrote no scene"

# An output folder under a regular file cannot exist: refused before the bake, naming it.
touch "$tmp/plain_file"
start=$(date +%s%N)
"$bin" bake "$scene" -o "$tmp/plain_file/out" "${slow[@]}" 2>"$tmp/stderr"
code=$?
ms=$((($(date +%s%N) - start) / 1000000))
[ "$code" -eq 1 ] || fail "an output folder under a file: exit $code, expected 1"
grep -q "plain_file/out: cannot write there" "$tmp/stderr" || fail "the message does not name the folder: $(cat "$tmp/stderr")"
grep -q '^baking:' "$tmp/stderr" && fail "the bake ran before the folder was refused"
[ "$ms" -lt 2000 ] || fail "refusing the folder took $ms ms"

# A read-only folder; root writes there regardless, so only a regular user can check it.
if [ "$(id -u)" -eq 0 ]; then
  echo "skipped the read-only folder check: running as root, which chmod does not stop"
else
  mkdir "$tmp/readonly"
  chmod 555 "$tmp/readonly"
  "$bin" bake "$scene" -o "$tmp/readonly/out" "${slow[@]}" 2>"$tmp/stderr"
  code=$?
  [ "$code" -eq 1 ] || fail "a read-only folder: exit $code, expected 1"
  grep -q "readonly: cannot write there" "$tmp/stderr" || fail "the message does not name the read-only folder"
  grep -q '^baking:' "$tmp/stderr" && fail "the bake ran before the read-only folder was refused"
  chmod 755 "$tmp/readonly"
fi

if [ "$failures" -ne 0 ]; then
  echo "$failures interrupt checks failed"
  exit 1
fi
echo "interrupt checks passed"
