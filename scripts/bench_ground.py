#!/usr/bin/env python3
"""Compare roadlabel with Patchwork++ (pypatchworkpp) and LineFit (linefit) on the same scans.

Usage: bench_ground.py --seq DIR --frames 000000 000001 000002 --roadlabel BIN --work DIR

Scoring (the Patchwork++ 2022 protocol, as `roadlabel eval-labels`): ground = gt 40 44 48 49
60 72 (70, 0, 1 not scored), predicted ground = 40 or 49 (Patchwork++/LineFit: their ground);
road = gt 40 60 (44, 0, 1 not scored), predicted road = 40 (Patchwork++/LineFit: their ground, as
they do not separate road from other ground). Pooled over the frames.
Timing: median milliseconds per scan, single thread, the algorithm only (no file I/O):
Patchwork++ = its own getTimeTaken(); LineFit = wall time around run(); roadlabel = its
per-frame stats `ms_total` (RAYON_NUM_THREADS=1, `label --repeat 3`: the median of warm
in-process repeats, as the Python loop is). Patchwork++ and roadlabel alternate in --repeat
rounds so that both are timed under the same machine load.
"""
import argparse, json, os, statistics, subprocess, time
import numpy as np

GROUND = [40, 44, 48, 49, 60, 72]
GROUND_SKIP = [70, 0, 1]
ROAD = [40, 60]
ROAD_SKIP = [44, 0, 1]


def conf(gt, positive, pred, skip):
    keep = ~np.isin(gt, skip)
    t, p = np.isin(gt, positive)[keep], pred[keep]
    return np.array([(t & p).sum(), (~t & p).sum(), (t & ~p).sum()], dtype=np.int64)


def prf(c):
    tp, fp, fn = (float(v) for v in c)
    d = lambda a, b: 100.0 * a / b if b > 0 else 0.0
    return d(tp, tp + fp), d(tp, tp + fn), d(2 * tp, 2 * tp + fp + fn), d(tp, tp + fp + fn)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--seq", required=True)
    ap.add_argument("--frames", nargs="+", required=True)
    ap.add_argument("--roadlabel", required=True)
    ap.add_argument("--work", required=True)
    ap.add_argument("--repeat", type=int, default=5)
    a = ap.parse_args()
    import pypatchworkpp
    import linefit

    scans = {f: np.fromfile(f"{a.seq}/velodyne/{f}.bin", dtype=np.float32).reshape(-1, 4) for f in a.frames}
    gts = {f: np.fromfile(f"{a.seq}/labels/{f}.label", dtype=np.uint32) & 0xFFFF for f in a.frames}
    rows = {}

    # Patchwork++ 1.4.1 (default parameters) and roadlabel (single thread, through the CLI on a
    # folder holding only these frames) are timed in alternating rounds, so that both see the
    # same machine load; each round runs every scan 3 times in each.
    pw = pypatchworkpp.patchworkpp(pypatchworkpp.Parameters())
    src = os.path.join(a.work, "velodyne")
    os.makedirs(src, exist_ok=True)
    for f in a.frames:
        dst = os.path.join(src, f + ".bin")
        if not os.path.exists(dst):
            os.symlink(os.path.abspath(f"{a.seq}/velodyne/{f}.bin"), dst)
    out = os.path.join(a.work, "out")
    env = dict(os.environ, RAYON_NUM_THREADS="1")
    pw_ms, rl_ms = [], []
    for rnd in range(a.repeat):
        for f in a.frames:
            for k in range(3):
                pw.estimateGround(scans[f])
                pw_ms.append(pw.getTimeTaken() / 1000.0)  # microseconds -> ms
        subprocess.run([a.roadlabel, "label", a.work, "--out", out, "--force", "--repeat", "3"],
                       check=True, env=env, stdout=subprocess.DEVNULL)
        rl_ms += [json.load(open(f"{out}/stats/{f}.json"))["stats"]["ms_total"] for f in a.frames]
    cg, cr = np.zeros(3, np.int64), np.zeros(3, np.int64)
    for f in a.frames:
        pw.estimateGround(scans[f])
        g = np.zeros(len(scans[f]), bool)
        g[np.asarray(pw.getGroundIndices(), dtype=np.int64)] = True
        cg += conf(gts[f], GROUND, g, GROUND_SKIP)
        cr += conf(gts[f], ROAD, g, ROAD_SKIP)
    rows["patchwork++"] = (cg, cr, statistics.median(pw_ms))

    # LineFit with its default parameters.
    lf = linefit.ground_seg()
    cg, cr, ms = np.zeros(3, np.int64), np.zeros(3, np.int64), []
    for f in a.frames:
        for k in range(a.repeat):
            t = time.perf_counter()
            lab = lf.run(scans[f][:, :3])
            ms.append(1000.0 * (time.perf_counter() - t))
        g = lab == 1
        cg += conf(gts[f], GROUND, g, GROUND_SKIP)
        cr += conf(gts[f], ROAD, g, ROAD_SKIP)
    rows["linefit"] = (cg, cr, statistics.median(ms))

    cg, cr = np.zeros(3, np.int64), np.zeros(3, np.int64)
    for f in a.frames:
        p = np.fromfile(f"{out}/labels/{f}.label", dtype=np.uint32) & 0xFFFF
        cg += conf(gts[f], GROUND, np.isin(p, [40, 49]), GROUND_SKIP)
        cr += conf(gts[f], ROAD, p == 40, ROAD_SKIP)
    rows["roadlabel"] = (cg, cr, statistics.median(rl_ms))

    print(f"frames {' '.join(a.frames)} of {a.seq}; median over {a.repeat} rounds x 3 runs per scan, single thread")
    print(f"{'method':<12} | {'gP':>6} {'gR':>6} {'gF1':>6} {'gIoU':>6} | {'rP':>6} {'rR':>6} {'rF1':>6} {'rIoU':>6} | {'ms/scan':>8}")
    for name, (cg, cr, m) in rows.items():
        g, r = prf(cg), prf(cr)
        print(f"{name:<12} | {g[0]:6.2f} {g[1]:6.2f} {g[2]:6.2f} {g[3]:6.2f} | {r[0]:6.2f} {r[1]:6.2f} {r[2]:6.2f} {r[3]:6.2f} | {m:8.2f}")
    print(f"ratio ms_per_scan roadlabel/patchwork++ {rows['roadlabel'][2] / rows['patchwork++'][2]:.3f}")


if __name__ == "__main__":
    main()
