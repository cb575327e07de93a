#!/usr/bin/env bash
# Reading speed of drive layouts: label the same 40 scans (SemanticKITTI 00 frames 0-5,
# cycled) as KITTI .bin files, as a KITTI raw synced drive (the real calibration files of
# ../shared/data/kitti-raw, timestamps) and as ROS 2 bags (MCAP, PointCloud2), side by side,
# ROUNDS (3) rounds alternating; bag.mcap has zstd chunks, plain.mcap uncompressed ones. The time is the whole
# process (opening and indexing the drive included), as a user waits for it.
# Usage: [THREADS=N] scripts/bench_drive_read.sh [BIN_DIR] (default target/debug).
set -euo pipefail
BIN=${1:-target/debug}
DATA=${DATA:-../shared/data/semantickitti/sequences/00/velodyne}
W=$(mktemp -d)
trap 'rm -rf "$W"' EXIT
mkdir -p "$W/bin"
for i in $(seq 0 39); do cp "$DATA/00000$((i % 6)).bin" "$W/bin/$(printf %06d "$i").bin"; done
RAW=${RAW:-../shared/data/kitti-raw/2011_09_26}
D="$W/raw/2011_09_26/2011_09_26_drive_0001_sync"
mkdir -p "$D/velodyne_points/data"
cp "$RAW"/calib_*.txt "$W/raw/2011_09_26/"
for i in $(seq 0 39); do
  cp "$W/bin/$(printf %06d "$i").bin" "$D/velodyne_points/data/$(printf %010d "$i").bin"
  printf '2011-09-26 13:02:%012.9f\n' "$(awk "BEGIN{print 25.964389445 + 0.1 * $i}")"
done >"$D/velodyne_points/timestamps.txt"
"$BIN/examples/scans_to_mcap" "$W/bin" "$W/bag.mcap" zstd
"$BIN/examples/scans_to_mcap" "$W/bin" "$W/plain.mcap" none
for round in $(seq 1 "${ROUNDS:-3}"); do
  for src in bin raw/2011_09_26/2011_09_26_drive_0001_sync bag.mcap plain.mcap; do
    t0=$(date +%s.%N)
    "$BIN/roadlabel" --threads "${THREADS:-2}" label "$W/$src" --out "$W/out_${src//\//_}" --force >/dev/null
    s=$(awk "BEGIN{printf \"%.3f\", $(date +%s.%N) - $t0}")
    echo "round $round ${src%%/*}: 40 scans in $s s = $(awk "BEGIN{printf \"%.1f\", 40/$s}") scans/s"
  done
done
