#!/usr/bin/env bash
# Benchmark roadlabel's ground/road labeller against Patchwork++ and LineFit on
# ../shared/data/semantickitti/sequences/00 frames 000000-000002 (see scripts/bench_ground.py
# for the scoring and timing rules), then the folder throughput with 1 and 2 threads and the
# peak memory of labelling a folder.
#
# Usage: scripts/bench_ground.sh            (from the repository root)
# Creates .venv-bench/ (gitignored) with pypatchworkpp, linefit and numpy from PyPI.
set -euo pipefail
cd "$(dirname "$0")/.."
SEQ=${SEQ:-../shared/data/semantickitti/sequences/00}
FRAMES=${FRAMES:-"000000 000001 000002"}
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT

if [ ! -x .venv-bench/bin/python ]; then
  python3 -m venv .venv-bench
fi
.venv-bench/bin/pip install -q pypatchworkpp linefit numpy
cargo build -q --release --bin roadlabel
BIN=target/release/roadlabel

.venv-bench/bin/python scripts/bench_ground.py --seq "$SEQ" --frames $FRAMES --roadlabel "$BIN" --work "$WORK/bench" --repeat "${REPEAT:-5}" > "$WORK/table.txt"

# Folder throughput: every scan of the sequence, linked 10 times (60 frames), 1 vs 2 threads.
mkdir -p "$WORK/folder/velodyne"
for k in $(seq 0 9); do
  for s in "$SEQ"/velodyne/*.bin; do
    ln -s "$(realpath "$s")" "$WORK/folder/velodyne/${k}_$(basename "$s")"
  done
done
wall() { # threads -> wall seconds of labelling the folder (best of 3)
  best=""
  for r in 1 2 3; do
    RAYON_NUM_THREADS=$1 "$BIN" label "$WORK/folder" --out "$WORK/out$1" --force > /dev/null
    w=$(.venv-bench/bin/python -c "import json;print(json.load(open('$WORK/out$1/summary.json'))['wall_s'])")
    best=$(.venv-bench/bin/python -c "print(min(float('$w'), float('${best:-1e9}')))")
  done
  echo "$best"
}
W1=$(wall 1)
W2=$(wall 2)
/usr/bin/time -f "%M" -o "$WORK/rss.txt" env RAYON_NUM_THREADS=2 "$BIN" label "$WORK/folder" --out "$WORK/outm" --force > /dev/null
RSS_MB=$(.venv-bench/bin/python -c "print(round(int(open('$WORK/rss.txt').read().split()[-1]) / 1024, 1))")
N=$(ls "$WORK/folder/velodyne" | wc -l)

head -n -1 "$WORK/table.txt"
.venv-bench/bin/python - "$N" "$W1" "$W2" "$RSS_MB" <<'PY'
import sys
n, w1, w2, rss = int(sys.argv[1]), float(sys.argv[2]), float(sys.argv[3]), sys.argv[4]
print(f"folder of {n} scans (with file I/O): 1 thread {n / w1:.1f} scans/s, 2 threads {n / w2:.1f} scans/s, speed-up {w1 / w2:.2f}x; peak memory (2 threads) {rss} MB")
PY
tail -n 1 "$WORK/table.txt"
