#!/usr/bin/env bash
# Reading speed of drive layouts: label the same 40 scans (SemanticKITTI 00 frames 0-5,
# cycled) as KITTI .bin files and as a ROS 2 bag (MCAP, PointCloud2), side by side, 3 rounds
# alternating; bag.mcap has zstd chunks, plain.mcap uncompressed ones. Usage: scripts/bench_drive_read.sh [BIN_DIR] (default target/debug).
set -euo pipefail
BIN=${1:-target/debug}
DATA=${DATA:-../shared/data/semantickitti/sequences/00/velodyne}
W=$(mktemp -d)
trap 'rm -rf "$W"' EXIT
mkdir -p "$W/bin"
for i in $(seq 0 39); do cp "$DATA/00000$((i % 6)).bin" "$W/bin/$(printf %06d "$i").bin"; done
"$BIN/examples/scans_to_mcap" "$W/bin" "$W/bag.mcap" zstd
"$BIN/examples/scans_to_mcap" "$W/bin" "$W/plain.mcap" none
for round in 1 2 3; do
  for src in bin bag.mcap plain.mcap; do
    line=$("$BIN/roadlabel" --threads "${THREADS:-2}" label "$W/$src" --out "$W/out_$src" --force)
    s=$(sed -E 's/.* in ([0-9.]+) s;.*/\1/' <<<"$line")
    echo "round $round $src: 40 scans in $s s = $(awk "BEGIN{printf \"%.1f\", 40/$s}") scans/s"
  done
done
