#!/bin/bash
# Shard scaling on this machine: label + project of a simulated 3-drive x 20-frame fleet
# (HDL-64E, 1242x375 images) as 1 shard with 1 thread, as 2 shards at once with 1 thread each,
# and (for reference) as 1 process with 2 threads; frames/s of each (median of REPS runs), and
# the per-frame CPU seconds and peak memory the shard reports record (what `plan` sizes with).
#
# Usage: scripts/bench_shards.sh [REPS]   (default 3; ROADLABEL_BIN overrides the binary)
set -euo pipefail
REPS=${1:-3}
ROOT=$(cd "$(dirname "$0")/.." && pwd)
BIN=${ROADLABEL_BIN:-$ROOT/target/release/roadlabel}
[ -x "$BIN" ] || (cd "$ROOT" && cargo build --release -p roadlabel)
W=$(mktemp -d /tmp/bench_shards.XXXXXX)
trap 'rm -rf "$W"' EXIT
cd "$W"
for i in 0 1 2; do
    "$BIN" simulate --out fleet/d$i --frames 20 --seed $((40 + i)) >/dev/null &
    echo "fleet/d$i/sequences/00" >> drives.txt
done
wait
frames=60

# One shard's pipeline: label then project its frames (the split is the same for both).
shard() { # OUT K N THREADS
    "$BIN" --threads "$4" label --drives drives.txt --out "$1/labels" --shard "$2/$3" >/dev/null
    "$BIN" --threads "$4" project --drives drives.txt --labels "$1/labels" --out "$1/ds" --shard "$2/$3" >/dev/null
}
now() { date +%s.%N; }
# Keeps a run's shard reports, drops its outputs (disk space).
reports() { # OUT
    for stage in labels ds; do mkdir -p "reports/$1/$stage"; cp "$1/$stage"/shards/*.json "reports/$1/$stage/"; done
    rm -rf "$1"
}
median() { sort -g | awk '{v[NR]=$1} END {print v[int((NR+1)/2)]}'; }

: > one.txt; : > two.txt; : > threads2.txt
printf 'load average before: %s\n' "$(cut -d' ' -f1-3 /proc/loadavg)" > load.txt
for r in $(seq "$REPS"); do
    t=$(now); shard "r$r-one" 0 1 1; echo "$frames / ($(now) - $t)" | bc -l >> one.txt
    reports "r$r-one"
    t=$(now); shard "r$r-two" 0 2 1 & shard "r$r-two" 1 2 1 & wait
    echo "$frames / ($(now) - $t)" | bc -l >> two.txt
    reports "r$r-two"
    t=$(now); shard "r$r-t2" 0 1 2; echo "$frames / ($(now) - $t)" | bc -l >> threads2.txt
    reports "r$r-t2"
done
cat load.txt
one=$(median < one.txt); two=$(median < two.txt); t2=$(median < threads2.txt)
printf 'load average after: %s\n' "$(cut -d' ' -f1-3 /proc/loadavg)"
printf '1 shard, 1 thread:      %.1f frames/s (runs: %s)\n' "$one" "$(tr '\n' ' ' < one.txt | xargs printf '%.1f ')"
printf '2 shards, 1 thread each: %.1f frames/s (runs: %s), %.2fx\n' "$two" "$(tr '\n' ' ' < two.txt | xargs printf '%.1f ')" "$(echo "$two / $one" | bc -l)"
printf '1 shard, 2 threads:     %.1f frames/s (runs: %s), %.2fx\n' "$t2" "$(tr '\n' ' ' < threads2.txt | xargs printf '%.1f ')" "$(echo "$t2 / $one" | bc -l)"
for stage in labels ds; do
    for f in reports/r1-one/$stage/0-of-1.json reports/r1-two/$stage/0-of-2.json reports/r1-t2/$stage/0-of-1.json; do
        grep -E '"(threads|done|cpu_s|peak_rss_mib)"' "$f" | tr -d ' \n' | sed "s|^|$f: |"
        echo
    done
done
