#!/usr/bin/env bash
# Every cargo-fuzz target of fuzz/ for SECONDS each (default 600), one after another, seeded
# with the real fixtures of tests/data; prints one line per target: executions, seconds,
# crashes. Needs the nightly toolchain and cargo-fuzz (`cargo install cargo-fuzz`).
# Usage: scripts/fuzz_all.sh [SECONDS] [TARGET ...]   (a crash stops with the reproducer's path)
set -euo pipefail
cd "$(dirname "$0")/.."
SECONDS_EACH=${1:-600}
shift || true
TARGETS=("$@")
[ ${#TARGETS[@]} -gt 0 ] || TARGETS=(kitti_bin nuscenes_bin labels ply pcd lzf mcap)
# The bag target's seeds: 200 points of the real scan as a zstd and an uncompressed bag,
# written by drives/examples/scans_to_mcap.
mcap_seeds() {
  local d=fuzz/seeds/mcap tmp
  [ -f "$d/zstd.mcap" ] && return
  tmp=$(mktemp -d)
  mkdir -p "$d" "$tmp/v"
  head -c 3200 tests/data/seq/velodyne/000000.bin >"$tmp/v/000000.bin"
  cp "$tmp/v/000000.bin" "$tmp/v/000001.bin"
  cargo run -q -p drives --example scans_to_mcap -- "$tmp/v" "$d/zstd.mcap" zstd >/dev/null
  cargo run -q -p drives --example scans_to_mcap -- "$tmp/v" "$d/plain.mcap" none >/dev/null
  rm -rf "$tmp"
}
seeds() {
  case "$1" in
    kitti_bin|nuscenes_bin) echo tests/data/seq/velodyne ;;
    labels) echo tests/data/seq/labels ;;
    ply) echo tests/data/ply ;;
    pcd|lzf) echo tests/data/pcd ;;
    mcap) mcap_seeds; echo fuzz/seeds/mcap ;;
  esac
}
for t in "${TARGETS[@]}"; do
  mkdir -p "fuzz/corpus/$t"
  log=$(mktemp)
  rc=0
  seed_dir=$(seeds "$t")
  (cd fuzz && cargo +nightly fuzz run "$t" "corpus/$t" "../$seed_dir" -- \
     -max_total_time="$SECONDS_EACH" -rss_limit_mb=4096 -print_final_stats=1) >"$log" 2>&1 || rc=$?
  runs=$(grep -oE 'stat::number_of_executed_units: *[0-9]+' "$log" | grep -oE '[0-9]+$' || echo '?')
  echo "$t: $runs executions in ${SECONDS_EACH} s, exit $rc$( [ $rc -eq 0 ] || echo ", see $log")"
  [ $rc -eq 0 ] && rm -f "$log"
done
