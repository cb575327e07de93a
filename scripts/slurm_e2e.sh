#!/bin/bash
# A real Slurm in the loop: install Slurm and munge (Debian packages), start a one-node cluster
# on localhost (munged, slurmctld, slurmd; 2 CPUs), simulate a 3-drive x 20-frame fleet, run
# `roadlabel label` and `roadlabel project` as the job arrays `roadlabel plan slurm` writes
# (N = 4, each with its merge job under --dependency=afterok), kill one project task mid-run,
# resubmit it, and compare the merged outputs with one single-process run of the same work
# list: every file byte-identical but the timings (the ms_* fields of stats/*.json, wall_s and
# median_ms_per_scan of summary.json). Cleans up after itself (daemons, files); the system's
# own Slurm and munge configuration is not touched (everything lives in a temp folder and
# SLURM_CONF points there).
#
# Usage (as root, from anywhere): scripts/slurm_e2e.sh
#   ROADLABEL_BIN=path   the binary to test (default: target/release/roadlabel, built if absent)
#   KEEP=1               keep the temp folder for inspection
# Last line on success: `slurm e2e: 4 shards, 60 frames, identical`. Not part of .ci/run: it
# needs root and a few minutes.
set -euo pipefail
t_start=$(date +%s)
N=4
DRIVES=3
FRAMES=20
if [ "$(id -u)" != 0 ]; then
    echo "slurm_e2e: run as root (it installs packages and starts daemons)" >&2
    exit 2
fi
ROOT=$(cd "$(dirname "$0")/.." && pwd)
BIN=${ROADLABEL_BIN:-$ROOT/target/release/roadlabel}
if [ ! -x "$BIN" ]; then
    (cd "$ROOT" && cargo build --release -p roadlabel)
fi
BIN=$(realpath "$BIN")

say() { echo "[$(( $(date +%s) - t_start )) s] $*"; }
fail() { echo "slurm e2e: FAILED: $*" >&2; exit 1; }

say "installing slurm-wlm and munge"
export DEBIAN_FRONTEND=noninteractive
apt-get install -y -qq slurm-wlm munge >/dev/null 2>&1 \
    || { apt-get update -qq && apt-get install -y -qq slurm-wlm munge >/dev/null; }

W=$(mktemp -d /tmp/slurm_e2e.XXXXXX)
chmod 700 "$W"
cleanup() {
    set +e
    for pid in "$W/slurmd.pid" "$W/slurmctld.pid" "$W/munge/munged.pid"; do
        [ -f "$pid" ] && kill "$(cat "$pid")" 2>/dev/null
    done
    sleep 1
    for pid in "$W/slurmd.pid" "$W/slurmctld.pid" "$W/munge/munged.pid"; do
        [ -f "$pid" ] && kill -9 "$(cat "$pid")" 2>/dev/null
    done
    if [ "${KEEP:-0}" = 1 ]; then echo "kept $W"; else rm -rf "$W"; fi
}
trap cleanup EXIT

say "starting munged, slurmctld, slurmd in $W"
mkdir -p "$W/munge" "$W/state" "$W/spool" "$W/cluster" "$W/single"
chmod 700 "$W/munge"
dd if=/dev/urandom of="$W/munge/munge.key" bs=1024 count=1 status=none
chmod 400 "$W/munge/munge.key"
munged --force --socket="$W/munge/munge.sock" --key-file="$W/munge/munge.key" \
    --pid-file="$W/munge/munged.pid" --log-file="$W/munge/munged.log" \
    --seed-file="$W/munge/munged.seed"
host=$(hostname -s)
cat > "$W/slurm.conf" <<EOF
ClusterName=e2e
SlurmctldHost=$host(127.0.0.1)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$W/munge/munge.sock
CredType=cred/munge
SlurmctldPort=16817
SlurmdPort=16818
StateSaveLocation=$W/state
SlurmdSpoolDir=$W/spool
SlurmctldPidFile=$W/slurmctld.pid
SlurmdPidFile=$W/slurmd.pid
SlurmctldLogFile=$W/slurmctld.log
SlurmdLogFile=$W/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
ReturnToService=2
MpiDefault=none
MinJobAge=600
NodeName=e2e1 NodeHostname=$host NodeAddr=127.0.0.1 CPUs=2 RealMemory=4000 State=UNKNOWN
PartitionName=e2e Nodes=e2e1 Default=YES MaxTime=INFINITE State=UP
EOF
export SLURM_CONF=$W/slurm.conf
slurmctld -f "$SLURM_CONF"
slurmd -f "$SLURM_CONF" -N e2e1
for _ in $(seq 60); do
    sinfo -h -N -o '%T' 2>/dev/null | grep -qE '^(idle|mixed|allocated)' && break
    sleep 1
done
sinfo -h -N -o '%T' | grep -qE '^idle' || fail "the node did not come up: $(sinfo -N 2>&1; tail -5 "$W/slurmd.log")"
say "cluster up: $(sinfo -h -N -o '%N %c CPUs %T')"

say "simulating $DRIVES drives x $FRAMES frames"
: > "$W/drives.txt"
for i in $(seq 0 $((DRIVES - 1))); do
    "$BIN" simulate --out "$W/fleet/d$i" --frames $FRAMES --seed $((40 + i)) >/dev/null &
    echo "fleet/d$i/sequences/00" >> "$W/drives.txt"
done
wait
total=$((DRIVES * FRAMES))

# Both runs use the same relative paths from their own folder, so even the paths recorded in
# summary.json and manifest.json agree, and one thread a process (summary.json records it).
say "single-process run"
(cd "$W/single" && "$BIN" --threads 1 label --drives ../drives.txt --out labels >/dev/null \
    && "$BIN" --threads 1 project --drives ../drives.txt --labels labels --out ds >/dev/null)

# Waits for jobs to leave the queue; prints each job's final state.
wait_jobs() {
    while [ -n "$(squeue -h -j "$1" 2>/dev/null)" ]; do sleep 0.5; done
}
state() { scontrol show job "$1" 2>/dev/null | grep -o 'JobState=[A-Z_]*' | sort -u | tr '\n' ' '; }

cd "$W/cluster"
"$BIN" plan slurm --shards $N --cpus 1 --jobs jobs/label -- label --drives ../drives.txt --out labels
"$BIN" plan slurm --shards $N --cpus 1 --jobs jobs/project -- project --drives ../drives.txt --labels labels --out ds

say "label: sbatch the array and its merge"
sub=$(sh jobs/label/submit.sh)
echo "$sub"
array=$(echo "$sub" | sed -E 's/array job ([0-9]+), merge job ([0-9]+)/\1/')
merge=$(echo "$sub" | sed -E 's/array job ([0-9]+), merge job ([0-9]+)/\2/')
wait_jobs "$array,$merge"
state "$merge" | grep -q COMPLETED || fail "label merge job $merge: $(state "$merge") $(cat jobs/label/logs/merge-* 2>/dev/null)"
say "label array $array: $(state "$array"); merge $merge: $(state "$merge")"

say "project: sbatch the array and its merge, then kill task 1 mid-run"
sub=$(sh jobs/project/submit.sh)
echo "$sub"
array=$(echo "$sub" | sed -E 's/array job ([0-9]+), merge job ([0-9]+)/\1/')
merge=$(echo "$sub" | sed -E 's/array job ([0-9]+), merge job ([0-9]+)/\2/')
# Shard 1 of 4 over 60 frames holds frames 15..30: drive d0's last 5 and d1's first 10. Kill it
# once it has written its first sample and before its report.
first=ds/d0/sequences/00/meta/000015_image_2.json
for _ in $(seq 3000); do
    [ -f "$first" ] && break
    sleep 0.02
done
[ -f "$first" ] || fail "task ${array}_1 never wrote $first"
scancel --signal=KILL "${array}_1"
written=$(find ds/d0/sequences/00/meta ds/d1/sequences/00/meta -name '*.json' 2>/dev/null \
    | grep -cE 'd0/.*/0000(1[5-9])_|d1/.*/0000(0[0-9])_' || true)
wait_jobs "$array,$merge"
[ -f ds/shards/1-of-$N.json ] && fail "task 1 finished before the kill landed (rerun the script)"
say "task ${array}_1 killed mid-run ($written of its 15 frames written at the kill); merge job: $(state "$merge")"
set +e
"$BIN" merge ds > merge_after_kill.txt 2>&1
rc=$?
set -e
cat merge_after_kill.txt
[ $rc = 1 ] && grep -q -- "--shard 1/$N" merge_after_kill.txt || fail "merge after the kill: exit $rc"

say "resubmitting task 1 and the merge"
again=$(sbatch --parsable --array=1 jobs/project/project.sbatch)
again=${again%%;*}
merge2=$(sbatch --parsable --dependency=afterok:"$again" --kill-on-invalid-dep=yes jobs/project/merge.sbatch)
merge2=${merge2%%;*}
wait_jobs "$again,$merge2"
state "$merge2" | grep -q COMPLETED || fail "project merge job $merge2: $(state "$merge2") $(cat jobs/project/logs/merge-* 2>/dev/null)"
redo=$(grep -E '"(done|skipped)"' ds/shards/1-of-$N.json | tr -d ' ,\n')
say "resubmitted task $again: $redo (only the unfinished frames redone); merge $merge2: $(state "$merge2")"
grep -q '"skipped": 0,' ds/shards/1-of-$N.json && fail "the resubmitted task redid every frame"

say "comparing with the single-process run"
untimed() {
    # stats/*.json are one line each: drop their ms_* fields; summary.json is pretty: drop lines.
    case "$1" in
        */stats/*.json) sed -E 's/"ms_[a-z_]*":[-0-9.eE+]+,?//g' "$1" ;;
        */summary.json) grep -vE '"(wall_s|median_ms_per_scan)"' "$1" ;;
        *) cat "$1" ;;
    esac
}
cd "$W"
(cd single && find . -type f | sort) > single.files
(cd cluster && find labels ds -type f -not -path '*/shards/*' | sed 's|^|./|' | sort) > cluster.files
diff single.files cluster.files || fail "the file lists differ"
compared=0
while read -r f; do
    cmp -s <(untimed "single/$f") <(untimed "cluster/$f") || fail "$f differs"
    compared=$((compared + 1))
done < single.files
labels=$(grep -c '\.label$' single.files)
masks=$(grep -cE '/(road|points)/' single.files)
say "$compared files identical ($labels .label, $masks masks, $(grep -c manifest.json single.files) manifest.json)"
say "done in $(( $(date +%s) - t_start )) s"
echo "slurm e2e: $N shards, $total frames, identical"
