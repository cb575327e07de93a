#!/usr/bin/env bash
# The label-quality matrix (docs/protocol.md): for every scene family x sensor (hdl-64e,
# vlp-16, vlp-32c, os1-64) x intensity (present, zero), simulate drives of a seed set, label
# them with roadlabel (`label --sensor S`, the preset's mount) and with Patchwork++ (defaults),
# and print ground P/R/F1, road P/R/F1 and the share of sidewalk labelled road per row, plus
# pooled lines. See scripts/label_matrix.py for the scoring rules.
#
# Usage: scripts/label_matrix.sh [OUT.json]      (from anywhere; OUT.json default label_matrix.json)
#   SEEDS=test (default), tuning or holdout   the seed set (test 200-204, tuning 100-104,
#                                    holdout 300-304: docs/protocol.md says when)
#   QUICK=1                          first seed of the set, 2 frames (about a minute on 2 cores)
#   FRAMES=4                         frames per seed
#   BIN=path/to/roadlabel            the binary (default: cargo build --release, then target/release)
#   JOBS=2                           drives processed at once
#   FAMILIES=urban,rural SENSORS=hdl-64e   a subset of the matrix (default: all)
#   LABEL_ARGS="--config c.toml"     extra arguments for `roadlabel label`
# Creates .venv-bench/ (gitignored) with pypatchworkpp and numpy from PyPI.
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
JSON=$(realpath -m "${1:-label_matrix.json}")
cd "$ROOT"
if [ -z "${BIN:-}" ]; then
  cargo build -q --release --bin roadlabel
  BIN="${CARGO_TARGET_DIR:-target}/release/roadlabel"
fi
BIN=$(realpath "$BIN")
if [ ! -x .venv-bench/bin/python ]; then
  python3 -m venv .venv-bench
fi
.venv-bench/bin/pip install -q pypatchworkpp numpy
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT
ARGS=(--roadlabel "$BIN" --work "$WORK" --json "$JSON" --seeds "${SEEDS:-test}"
      --frames "${FRAMES:-4}" --jobs "${JOBS:-2}")
[ -n "${FAMILIES:-}" ] && ARGS+=(--families "$FAMILIES")
[ -n "${SENSORS:-}" ] && ARGS+=(--sensors "$SENSORS")
[ -n "${LABEL_ARGS:-}" ] && ARGS+=(--label-args "$LABEL_ARGS")
if [ "${QUICK:-0}" = 1 ]; then
  ARGS+=(--quick)
fi
.venv-bench/bin/python scripts/label_matrix.py "${ARGS[@]}"
echo "table written to $JSON"
