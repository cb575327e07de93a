#!/usr/bin/env bash
# Train-step / eval benchmark of trainer's PSPNet (candle + trainer::ops fast kernels) against
# the same network in PyTorch, in one run, on the same threads.
#
#   scripts/bench_train_vs_torch.sh            # batch 4, 3x256x512, 2 threads, 3 timed iters
#   THREADS=2 ITERS=5 BATCH=4 scripts/bench_train_vs_torch.sh
#
# Uses the venv in $BENCH_VENV (default .venv at the repository root); if it has no torch, it is
# created / completed with `pip install torch numpy` (PyPI; set TORCH_INDEX_URL to use another
# index, e.g. https://download.pytorch.org/whl/cpu for the CPU-only wheel).
# Each measurement runs in its own process so that peak memory (VmHWM) belongs to it alone.
# Ends with:  ratio train_step resnet18 R / ratio train_step resnet34 R / ratio eval_forward resnet18 R
# (candle time / PyTorch time) and the peak-memory ratios.
set -euo pipefail
cd "$(dirname "$0")/.."

THREADS=${THREADS:-2}
ITERS=${ITERS:-3}
BATCH=${BATCH:-4}
H=${HEIGHT:-256}
W=${WIDTH:-512}
VENV=${BENCH_VENV:-.venv}

if ! "$VENV/bin/python" -c "import torch, numpy" 2>/dev/null; then
    [ -x "$VENV/bin/python" ] || python3 -m venv "$VENV"
    if [ -n "${TORCH_INDEX_URL:-}" ]; then
        "$VENV/bin/pip" install --index-url "$TORCH_INDEX_URL" torch
        "$VENV/bin/pip" install numpy
    else
        "$VENV/bin/pip" install torch numpy
    fi
fi
PY="$VENV/bin/python"

export RAYON_NUM_THREADS=$THREADS OMP_NUM_THREADS=$THREADS MKL_NUM_THREADS=$THREADS
# Build once and run the binary itself (no cargo between measurements, no rebuild mid-run).
BIN=$(cargo bench -p trainer --bench train_vs_torch --no-run --message-format=json 2>/dev/null |
    "$PY" -c 'import json, sys
for l in sys.stdin:
    m = json.loads(l)
    if m.get("reason") == "compiler-artifact" and m.get("executable") and m["target"]["name"] == "train_vs_torch":
        print(m["executable"])')
[ -x "$BIN" ] || { echo "could not build the train_vs_torch bench" >&2; exit 1; }

COMMON=(--batch "$BATCH" --height "$H" --width "$W" --iters "$ITERS")
rust() { "$BIN" "$@" "${COMMON[@]}"; }
torch() { "$PY" scripts/bench_torch.py "$@" "${COMMON[@]}" --threads "$THREADS"; }

OUT=$(mktemp)
trap 'rm -f "$OUT"' EXIT
{
    echo "== machine: $(nproc) cores, $THREADS threads per side, batch $BATCH, 3x${H}x${W}"
    echo "== torch $("$PY" -c 'import torch; print(torch.__version__)'), load average before: $(cut -d' ' -f1-3 /proc/loadavg)"
    rust matmul | sed 's/^/candle /'
    torch matmul | sed 's/^/torch /'
    rust layers | sed 's/^/candle /'
    torch layers | sed 's/^/torch /'
    for e in resnet18 resnet34; do
        rust train --encoder $e | sed 's/^/candle /'
        torch train --encoder $e | sed 's/^/torch /'
    done
    rust eval --encoder resnet18 | sed 's/^/candle /'
    torch eval --encoder resnet18 | sed 's/^/torch /'
    echo "== load average after: $(cut -d' ' -f1-3 /proc/loadavg)"
} | tee "$OUT"

"$PY" - "$OUT" <<'PYEOF'
import sys
rows = [l.split() for l in open(sys.argv[1]) if not l.startswith("==")]
mm = {r[0]: float(r[2]) for r in rows if r[1] == "matmul_gflops"}
print()
print(f"matmul ceiling (2048^3 f32): candle {mm.get('candle', 0):.0f} GFLOP/s, torch {mm.get('torch', 0):.0f} GFLOP/s")
lay = {}
for r in rows:
    if r[1] == "layer":
        lay.setdefault(r[2], {})[r[0]] = dict(zip(r[3::2], map(float, r[4::2])))
print(f"{'layer':20s} {'candle fwd/bwd ms':>20s} {'torch fwd/bwd ms':>20s} {'candle GFLOP/s f/b':>20s} {'torch GFLOP/s f/b':>20s}")
for name, d in lay.items():
    c, t = d.get("candle", {}), d.get("torch", {})
    f = lambda x, a, b: f"{x.get(a, 0):.1f}/{x.get(b, 0):.1f}"
    print(f"{name:20s} {f(c,'fwd_ms','bwd_ms'):>20s} {f(t,'fwd_ms','bwd_ms'):>20s} {f(c,'fwd_gflops','bwd_gflops'):>20s} {f(t,'fwd_gflops','bwd_gflops'):>20s}")
times, mem = {}, {}
for r in rows:
    if r[1] == "time":
        times.setdefault((r[2], r[3]), {})[r[0]] = float(r[4])
    if r[1] == "peak_rss_mib":
        mem.setdefault((r[2], r[3]), {})[r[0]] = float(r[4])
print()
for (what, enc), d in times.items():
    m = mem.get((what, enc), {})
    print(f"{what} {enc}: candle {d['candle']:.3f} s, torch {d['torch']:.3f} s; peak RSS candle {m.get('candle', 0):.0f} MiB, torch {m.get('torch', 0):.0f} MiB")
for key in [("train_step", "resnet18"), ("train_step", "resnet34"), ("eval_forward", "resnet18")]:
    if key in mem:
        print(f"memory_ratio {key[0]} {key[1]} {mem[key]['candle'] / mem[key]['torch']:.3f}")
for key in [("train_step", "resnet18"), ("train_step", "resnet34"), ("eval_forward", "resnet18")]:
    if key in times:
        print(f"ratio {key[0]} {key[1]} {times[key]['candle'] / times[key]['torch']:.3f}")
PYEOF
