#!/usr/bin/env bash
# scripts/slurm/lightbake-farm on a real one-node Slurm cluster: brings up munged (as the munge
# user), slurmctld and slurmd on localhost from Debian's slurm-wlm and munge, with a generated
# slurm.conf (ProctrackType=proctrack/linuxproc, TaskPlugin=task/none, ports of its own, state,
# spool, logs and the munge socket in a temporary folder), bakes the example in 4 shards
# through the script (a job array and a merge job after it) and compares every file with a
# local `lightbake bake`. Every daemon it started is stopped on exit (by its process id).
#
# usage: tests/slurm_test.sh <lightbake-binary> <source-dir>
# LIGHTBAKE_SLURM_SCENE (a scene file) and LIGHTBAKE_SLURM_FLAGS (bake flags, split on spaces)
# bake another scene than the example, to time it (the wall times are printed).
# Needs root; installs slurm-wlm and munge with apt-get when they are missing. Exit 0 the same
# bytes, 1 a difference or a failed step, 77 skipped (the reason printed).
set -u
bin=$(realpath "$1")
src=$(cd "$2" && pwd)
skip() {
  echo "SKIPPED: $*"
  exit 77
}

[ "$(id -u)" -eq 0 ] || skip "not root (slurmd and munged are started as root and munge)"
if ! command -v slurmctld >/dev/null 2>&1 || ! command -v munged >/dev/null 2>&1; then
  command -v apt-get >/dev/null 2>&1 || skip "slurm-wlm / munge missing and no apt-get"
  echo "installing Debian's slurm-wlm and munge (apt-get)"
  log=$(mktemp)
  export DEBIAN_FRONTEND=noninteractive
  { apt-get update -qq && apt-get install -y -qq --no-install-recommends slurm-wlm munge; } \
    >"$log" 2>&1 || skip "apt-get install slurm-wlm munge failed (log: $log)"
fi
for c in slurmctld slurmd munged mungekey sbatch sinfo scontrol; do
  command -v "$c" >/dev/null 2>&1 || skip "$c not found after installing slurm-wlm and munge"
done
id munge >/dev/null 2>&1 || skip "no munge user (the munge package makes it)"

tmp=$(mktemp -d)
chmod 755 "$tmp"
pids=()
failures=0
fail() {
  echo "FAIL: $*"
  failures=$((failures + 1))
}
stop_all() {
  local p
  for p in "${pids[@]+"${pids[@]}"}"; do kill "$p" 2>/dev/null; done
  [ -f "$tmp/munge/munged.pid" ] && kill "$(cat "$tmp/munge/munged.pid")" 2>/dev/null
  for p in "${pids[@]+"${pids[@]}"}"; do
    for _ in $(seq 50); do kill -0 "$p" 2>/dev/null || break; sleep 0.1; done
    kill -9 "$p" 2>/dev/null
  done
  sleep 0.2
  rm -rf "$tmp"
}
trap stop_all EXIT
dump_logs() {
  for f in "$tmp"/log/*.log "$tmp"/work/out.parts/logs/*.log; do
    [ -f "$f" ] && { echo "--- $f"; tail -15 "$f"; }
  done
}

# munged, as the munge user, on a socket of its own
mkdir -p "$tmp/munge" "$tmp/state" "$tmp/spool" "$tmp/log" "$tmp/work"
chown munge: "$tmp/munge"
chmod 700 "$tmp/munge"
runuser -u munge -- mungekey --create --keyfile "$tmp/munge/munge.key" >/dev/null 2>&1 ||
  skip "mungekey could not make a key"
socket=$tmp/munge/munge.socket
runuser -u munge -- munged --key-file "$tmp/munge/munge.key" --socket "$socket" \
  --pid-file "$tmp/munge/munged.pid" --log-file "$tmp/munge/munged.log" \
  --seed-file "$tmp/munge/munged.seed" --force >/dev/null 2>&1 ||
  { cat "$tmp/munge/munged.log" 2>/dev/null; skip "munged did not start"; }
for _ in $(seq 50); do [ -S "$socket" ] && break; sleep 0.1; done

# slurm.conf for this host as slurmd sees it, on ports of this run
host=$(hostname -s)
node=$(slurmd -C 2>/dev/null | head -1 | sed 's/ *UpTime=.*//')
[ -n "$node" ] || skip "slurmd -C printed no node line"
port=$((20000 + $$ % 20000))
conf=$tmp/slurm.conf
cat >"$conf" <<EOF
ClusterName=lightbaketest
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=$port
SlurmdPort=$((port + 1))
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$socket
CredType=cred/munge
StateSaveLocation=$tmp/state
SlurmdSpoolDir=$tmp/spool
SlurmctldPidFile=$tmp/slurmctld.pid
SlurmdPidFile=$tmp/slurmd.pid
SlurmctldLogFile=$tmp/log/slurmctld.log
SlurmdLogFile=$tmp/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SwitchType=switch/none
MpiDefault=none
ReturnToService=2
SchedulerType=sched/builtin
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MinJobAge=300
$node NodeAddr=127.0.0.1 State=UNKNOWN
PartitionName=lbtest Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
export SLURM_CONF=$conf
slurmctld -D -i -f "$conf" >"$tmp/log/slurmctld.out" 2>&1 &
pids+=($!)
slurmd -D -f "$conf" -N "$host" >"$tmp/log/slurmd.out" 2>&1 &
pids+=($!)
up=""
for _ in $(seq 100); do
  state=$(sinfo -h -p lbtest -o %T 2>/dev/null | head -1)
  case $state in idle* | mix* | alloc*) up=1; break ;; esac
  sleep 0.2
done
if [ -z "$up" ]; then
  dump_logs
  skip "the one-node cluster did not come up (sinfo: ${state:-nothing})"
fi
echo "one-node Slurm cluster up on port $port (node $host)"

# The farm: 4 shards and the merge, against a local bake
scene=$tmp/work/cornell_box.gltf
cp "$src/examples/cornell_box.gltf" "$tmp/work/"
flags=(--texels-per-unit 24 --samples 8 --ao 0.5)
if [ -n "${LIGHTBAKE_SLURM_SCENE:-}" ]; then
  scene=$(realpath "$LIGHTBAKE_SLURM_SCENE")
  read -r -a flags <<<"${LIGHTBAKE_SLURM_FLAGS:-}"
fi
start=$(date +%s.%N)
"$src/scripts/slurm/lightbake-farm" -n 4 -p lbtest -c 1 -t 10 --lightbake "$bin" \
  "$scene" -o "$tmp/work/out" -- "${flags[@]+"${flags[@]}"}" >"$tmp/farm.out" 2>&1 || {
  cat "$tmp/farm.out"
  fail "lightbake-farm failed"
}
cat "$tmp/farm.out"
merge=$(sed -n 's/^merge: job \([0-9]*\).*/\1/p' "$tmp/farm.out")
state=""
for _ in $(seq 600); do
  state=$(scontrol show job "$merge" 2>/dev/null | sed -n 's/.*JobState=\([A-Z_]*\).*/\1/p')
  case $state in COMPLETED | FAILED | CANCELLED | TIMEOUT | NODE_FAIL | OUT_OF_MEMORY) break ;; esac
  sleep 0.2
done
wall=$(echo "$(date +%s.%N) - $start" | bc)
[ "$state" = COMPLETED ] || { dump_logs; fail "the merge job ended $state"; }
echo "slurm: 4 shards + merge in ${wall} s"
start=$(date +%s.%N)
"$bin" bake "$scene" -o "$tmp/work/local" "${flags[@]+"${flags[@]}"}" --quiet 2>/dev/null ||
  fail "the local bake failed"
echo "local bake: $(echo "$(date +%s.%N) - $start" | bc) s"
for f in $(cd "$tmp/work/local" && ls); do
  [ "$f" = report.json ] && continue
  cmp -s "$tmp/work/local/$f" "$tmp/work/out/$f" || fail "$f differs from the local bake's"
done
[ -f "$tmp/work/out/report.json" ] || fail "the merge wrote no report.json"

if [ "$failures" -ne 0 ]; then
  echo "$failures slurm checks failed"
  exit 1
fi
echo "slurm checks passed"
