#!/usr/bin/env bash
# Bake farms through the command line: `bake --shard I/N` + `merge` write the bytes of one
# `bake` (2, 4 and 7 shards; parts in one folder or in several; merged from another working
# folder); parts that do not belong together are refused naming the file, nothing written;
# `--checkpoint` / `--resume` after kill -9, SIGINT and SIGTERM give the bytes of an uninterrupted
# bake, and so does a 16-sample checkpoint resumed to 64 samples.
# usage: tests/farm_test.sh <lightbake-binary> <source-dir>
set -u
bin=$(realpath "$1")
src=$(cd "$2" && pwd)
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
failures=0
scene="$src/examples/cornell_box.gltf"
opts=(--texels-per-unit 32 --samples 16 --ao 0.5 --format both --quiet)

fail() {
  echo "FAIL: $*"
  failures=$((failures + 1))
}

# same <want folder> <got folder>: every file the same bytes; report.json without its timings.
same() {
  local want=$1 got=$2 f
  for f in $(cd "$want" && ls); do
    if [ "$f" = report.json ]; then
      python3 - "$want/$f" "$got/$f" <<'EOF' || fail "$got/report.json differs from $want's (timings aside)"
import json, sys
def strip(v):
    if isinstance(v, dict):
        return {k: strip(x) for k, x in v.items()
                if not any(t in k.lower() for t in ("seconds", "persecond", "time"))}
    return [strip(x) for x in v] if isinstance(v, list) else v
a, b = (strip(json.load(open(p))) for p in sys.argv[1:])
sys.exit(0 if a == b else 1)
EOF
    else
      cmp -s "$want/$f" "$got/$f" || fail "$got/$f differs from $want/$f"
    fi
  done
  [ "$(cd "$want" && ls)" = "$(cd "$got" && ls)" ] || fail "$got holds other files than $want"
}

# expect_error <code> <text> <description> <command...>: fails unless the command exits with
# <code> and its stderr holds <text>.
expect_error() {
  local want=$1 text=$2 what=$3
  shift 3
  "$@" >"$tmp/stdout" 2>"$tmp/stderr"
  local got=$?
  [ "$got" -eq "$want" ] || fail "$what: exit $got, expected $want: $(head -3 "$tmp/stderr")"
  grep -qF -- "$text" "$tmp/stderr" || fail "$what: stderr lacks \"$text\": $(head -3 "$tmp/stderr")"
}

"$bin" bake "$scene" -o "$tmp/single" "${opts[@]}" || fail "the single bake failed"

# 2, 4 and 7 shards into one folder, merged
for n in 2 4 7; do
  for ((i = 0; i < n; i++)); do
    "$bin" bake "$scene" -o "$tmp/parts$n" "${opts[@]}" --shard "$i/$n" ||
      fail "shard $i/$n failed"
  done
  [ "$(ls "$tmp/parts$n" | wc -l)" -eq "$n" ] || fail "$n shards wrote $(ls "$tmp/parts$n")"
  "$bin" merge "$tmp/parts$n" -o "$tmp/merged$n" --quiet || fail "the merge of $n shards failed"
  same "$tmp/single" "$tmp/merged$n"
done
# Parts named one by one, from folders of their own, with other --threads
mkdir -p "$tmp/own0" "$tmp/own1"
cp "$tmp/parts2/shard-0-of-2.lbpart" "$tmp/own0/"
cp "$tmp/parts2/shard-1-of-2.lbpart" "$tmp/own1/"
"$bin" merge "$tmp/own1/shard-1-of-2.lbpart" "$tmp/own0" -o "$tmp/merged_own" --threads 1 \
  --quiet || fail "the merge of parts in folders of their own failed"
same "$tmp/single" "$tmp/merged_own"
# Shards run with a relative scene path in the source folder, merged from another folder
(cd "$src" && for i in 0 1; do
  "$bin" bake examples/cornell_box.gltf -o "$tmp/rel" "${opts[@]}" --shard "$i/2" || exit 1
done) || fail "the shards with a relative path failed"
(cd "$tmp" && "$bin" merge rel -o merged_rel --quiet) || fail "the merge from another folder failed"
for f in cornell_box.glb lightmap_0.exr lightmap_0.hdr ao_0.exr; do
  cmp -s "$tmp/single/$f" "$tmp/merged_rel/$f" || fail "merged_rel/$f differs"
done

# Parts that do not belong together: an error naming the file, nothing written
p4=$tmp/parts4
mkdir -p "$tmp/missing" "$tmp/twice" "$tmp/seed" "$tmp/trunc" "$tmp/flip"
cp "$p4"/shard-{0,1,2}-of-4.lbpart "$tmp/missing/"
expect_error 1 "shard 3 of 4 missing" "a missing shard" "$bin" merge "$tmp/missing" -o "$tmp/bad"
cp "$p4/shard-1-of-4.lbpart" "$tmp/twice/"
expect_error 1 "shard 1 of 4 given twice: $p4/shard-1-of-4.lbpart and $tmp/twice/shard-1-of-4.lbpart" \
  "a doubled shard" "$bin" merge "$p4" "$tmp/twice" -o "$tmp/bad"
"$bin" bake "$scene" -o "$tmp/seed" "${opts[@]}" --seed 3 --shard 2/4 || fail "the reseeded shard failed"
cp "$p4"/shard-{0,1,3}-of-4.lbpart "$tmp/seed/"
expect_error 1 "seed/shard-2-of-4.lbpart: not of the same bake as $tmp/seed/shard-0-of-4.lbpart: the options differ" \
  "a shard of other options" "$bin" merge "$tmp/seed" -o "$tmp/bad"
cp "$p4"/shard-*.lbpart "$tmp/trunc/"
head -c 3000 "$p4/shard-2-of-4.lbpart" >"$tmp/trunc/shard-2-of-4.lbpart"
expect_error 1 "trunc/shard-2-of-4.lbpart: truncated" "a truncated part" \
  "$bin" merge "$tmp/trunc" -o "$tmp/bad"
cp "$p4"/shard-*.lbpart "$tmp/flip/"
python3 -c "import sys; p = sys.argv[1]; b = bytearray(open(p, 'rb').read()); b[len(b) // 2] ^= 1; open(p, 'wb').write(b)" \
  "$tmp/flip/shard-1-of-4.lbpart"
expect_error 1 "flip/shard-1-of-4.lbpart: checksum mismatch" "a flipped byte" \
  "$bin" merge "$tmp/flip" -o "$tmp/bad"
mkdir -p "$tmp/empty"
expect_error 1 "empty: no shard-*-of-*.lbpart" "an empty folder" "$bin" merge "$tmp/empty" -o "$tmp/bad"
[ -e "$tmp/bad" ] && fail "a refused merge wrote $(ls -A "$tmp/bad")"
expect_error 2 "--shard" "a shard out of range" "$bin" bake "$scene" -o "$tmp/bad" --shard 4/4
expect_error 2 "--time-budget cannot bound a shard" "a shard with a time budget" \
  "$bin" bake "$scene" -o "$tmp/bad" --shard 0/2 --time-budget 5
[ -e "$tmp/bad" ] && fail "a refused shard wrote $(ls -A "$tmp/bad")"

# Checkpoints: kill -9 mid-bake, then --resume: the bytes of an uninterrupted bake
slow=(--texels-per-unit 128 --samples 64 --quiet)
"$bin" bake "$scene" -o "$tmp/straight" "${slow[@]}" || fail "the uninterrupted bake failed"
"$bin" bake "$scene" -o "$tmp/killed" "${slow[@]}" --checkpoint "$tmp/ck" 2>"$tmp/stderr" &
pid=$!
for _ in $(seq 600); do
  [ -e "$tmp/ck/checkpoint-0-of-1.lbpart" ] && break
  sleep 0.02
done
kill -9 "$pid"
wait "$pid" 2>/dev/null
[ -e "$tmp/ck/checkpoint-0-of-1.lbpart" ] || fail "no checkpoint appeared before kill -9"
[ -e "$tmp/killed/cornell_box.glb" ] && echo "note: the bake finished before kill -9"
"$bin" bake "$scene" -o "$tmp/killed" "${slow[@]}" --resume "$tmp/ck" 2>"$tmp/stderr" ||
  fail "the resumed bake failed: $(cat "$tmp/stderr")"
same "$tmp/straight" "$tmp/killed"
# SIGINT / SIGTERM with a checkpoint: says where the checkpoint is; resumed, the same bytes
for case in INT:130 TERM:143; do
  IFS=: read -r signal want <<<"$case"
  "$bin" bake "$scene" -o "$tmp/stopped$signal" --texels-per-unit 128 --samples 64 \
    --checkpoint "$tmp/ci$signal" 2>"$tmp/stderr" &
  pid=$!
  for _ in $(seq 600); do
    grep -q '^baking:' "$tmp/stderr" && break
    sleep 0.02
  done
  kill "-$signal" "$pid"
  wait "$pid"
  code=$?
  [ "$code" -eq "$want" ] || fail "SIG$signal with --checkpoint: exit $code, expected $want"
  grep -q "interrupted (SIG$signal): no light maps written; checkpoint $tmp/ci$signal/checkpoint-0-of-1.lbpart holds" \
    "$tmp/stderr" ||
    fail "SIG$signal with --checkpoint does not say where the checkpoint is: $(tail -2 "$tmp/stderr")"
  [ -e "$tmp/stopped$signal" ] && fail "SIG$signal with --checkpoint wrote $(ls -A "$tmp/stopped$signal")"
  "$bin" bake "$scene" -o "$tmp/stopped$signal" "${slow[@]}" --resume "$tmp/ci$signal" ||
    fail "resuming after SIG$signal failed"
  same "$tmp/straight" "$tmp/stopped$signal"
done

# More samples onto a finished bake: 16 with --checkpoint, then --resume with 64
"$bin" bake "$scene" -o "$tmp/s16" --texels-per-unit 32 --samples 16 --ao 0.5 --quiet \
  --checkpoint "$tmp/c16" || fail "the 16-sample bake failed"
"$bin" bake "$scene" -o "$tmp/s64" --texels-per-unit 32 --samples 64 --ao 0.5 --quiet ||
  fail "the 64-sample bake failed"
"$bin" bake "$scene" -o "$tmp/s16to64" --texels-per-unit 32 --samples 64 --ao 0.5 --quiet \
  --resume "$tmp/c16" || fail "16 -> 64 samples failed"
same "$tmp/s64" "$tmp/s16to64"
# ... per shard too
for i in 0 1; do
  "$bin" bake "$scene" -o "$tmp/sh16" --texels-per-unit 32 --samples 16 --ao 0.5 --quiet \
    --shard "$i/2" --checkpoint "$tmp/shc" || fail "shard $i at 16 samples failed"
  "$bin" bake "$scene" -o "$tmp/sh64" --texels-per-unit 32 --samples 64 --ao 0.5 --quiet \
    --shard "$i/2" --resume "$tmp/shc" || fail "shard $i 16 -> 64 failed"
done
"$bin" merge "$tmp/sh64" -o "$tmp/sh64merged" --quiet || fail "the merge of resumed shards failed"
same "$tmp/s64" "$tmp/sh64merged"
# A checkpoint of other options, or holding more samples than asked (the resumed run went on
# checkpointing into its folder: 64 now): refused, naming it
expect_error 1 "c16/checkpoint-0-of-1.lbpart: not of the same bake as this bake: the options differ" \
  "a checkpoint of other options" "$bin" bake "$scene" -o "$tmp/bad" --texels-per-unit 32 \
  --samples 64 --ao 0.7 --resume "$tmp/c16"
expect_error 1 "c16/checkpoint-0-of-1.lbpart: holds 64 samples per texel, more than the 8 of --samples" "fewer samples than held" \
  "$bin" bake "$scene" -o "$tmp/bad" --texels-per-unit 32 --samples 8 --ao 0.5 --resume "$tmp/c16"
expect_error 1 "no checkpoint to resume from" "an empty --resume folder" \
  "$bin" bake "$scene" -o "$tmp/bad" "${opts[@]}" --resume "$tmp/nothing_here"
[ -e "$tmp/bad" ] && fail "a refused resume wrote $(ls -A "$tmp/bad")"

if [ "$failures" -ne 0 ]; then
  echo "$failures farm checks failed"
  exit 1
fi
echo "farm checks passed"
