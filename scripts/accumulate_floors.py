#!/usr/bin/env python3
"""Labels from neighbouring scans against scan-by-scan labels: the floors of `label --accumulate K`.

Usage: accumulate_floors.py --roadlabel BIN --work DIR [--seeds test|tuning] [--frames 8]
                            [--k 2] [--moving-cars 5] [--families urban,highway]
                            [--sensors hdl-64e,vlp-16] [--kitti SEQ] [--json OUT.json]
                            [--config PARAMS.toml]

For every family x sensor x seed, `roadlabel simulate --family F --sensor S --seed N
--moving-cars M` writes FRAMES scans with moving vehicles (moving-car, 252); each drive is
labelled scan by scan (`label --sensor S`) and with `--accumulate K`, and both are scored:

- road P / R / F1 over every point (bench_ground.py's rules: gt road 40 60, 44 0 1 unscored);
- road recall beyond 30 m: gt road points more than 30 m (horizontal) from the sensor;
- flips: the share of static points (gt neither 0, 1 nor 252-259) of a scan whose road /
  not-road label differs from the majority label of the previous scan's static points in the
  same 0.2 m voxel of the drive's first lidar frame (poses.txt + calib.txt's Tr), over the
  points whose voxel holds a point of the previous scan; the same measure of the ground
  truth's road labels is printed beside it (what a perfect labelling flips: voxels across a
  road edge, ground truth that changes between scans);
- moving points labelled road: the share of gt 252-259 points labelled 40.

Counts are pooled over the frames and seeds of a sensor (and over everything for `all`).
With --kitti SEQ (a SemanticKITTI sequence folder with velodyne/, labels/, poses.txt and
calib.txt), the frames with labels are scored the same way (every scan of the folder is
labelled, so frames with labels have neighbours on both sides where the folder has them).
Seed sets (docs/protocol.md): tuning = 100-104 (choose parameters here), test = 200-204,
holdout = 300-304 (for a change whose development looked at the test seeds: run once).
"""
import argparse, json, os, subprocess, sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from bench_ground import ROAD, ROAD_SKIP, conf, prf  # noqa: E402

SEEDS = {"tuning": [100, 101, 102, 103, 104], "test": [200, 201, 202, 203, 204],
         "holdout": [300, 301, 302, 303, 304]}
VOXEL_M = 0.2
FAR_M = 30.0


def run(cmd, threads="2"):
    r = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                       env=dict(os.environ, RAYON_NUM_THREADS=threads))
    if r.returncode != 0:
        sys.exit(f"failed ({r.returncode}): {' '.join(cmd)}\n{r.stderr}")


def lidar_poses(seq):
    P = np.loadtxt(os.path.join(seq, "poses.txt")).reshape(-1, 3, 4)
    tr = None
    for line in open(os.path.join(seq, "calib.txt")):
        k, v = line.split(":", 1)
        if k.strip() in ("Tr", "Tr_velo_to_cam"):
            tr = np.vstack([np.array(v.split(), float).reshape(3, 4), [0, 0, 0, 1]])
    H = lambda p: np.vstack([p, [0, 0, 0, 1]])
    L = [np.linalg.inv(tr) @ H(p) @ tr for p in P]
    return [np.linalg.inv(L[0]) @ m for m in L]


def zero():
    return {"road": np.zeros(3, np.int64), "far": np.zeros(2, np.int64),
            "flip": np.zeros(2, np.int64), "flip_gt": np.zeros(2, np.int64),
            "moving": np.zeros(2, np.int64), "frames": 0}


def add(a, b):
    for k in a:
        a[k] = a[k] + b[k]


def score_drive(seq, pred_dir, frames):
    """Counts over `frames` (names) of a sequence folder against pred_dir/labels."""
    poses = lidar_poses(seq)
    c = zero()
    prev = None
    for name in frames:
        pts = np.fromfile(os.path.join(seq, "velodyne", name + ".bin"), np.float32).reshape(-1, 4)
        gt = np.fromfile(os.path.join(seq, "labels", name + ".label"), np.uint32) & 0xFFFF
        pred = np.fromfile(os.path.join(pred_dir, "labels", name + ".label"), np.uint32) & 0xFFFF
        assert len(gt) == len(pred) == len(pts), name
        road = pred == 40
        c["road"] += conf(gt, ROAD, road, ROAD_SKIP)
        far = np.isin(gt, ROAD) & (np.hypot(pts[:, 0], pts[:, 1]) > FAR_M)
        c["far"] += [int((far & road).sum()), int(far.sum())]
        mov = (gt >= 252) & (gt <= 259)
        c["moving"] += [int((mov & road).sum()), int(mov.sum())]
        static = ~mov & ~np.isin(gt, [0, 1])
        m = poses[int(name)]
        w = pts[static, :3] @ m[:3, :3].T + m[:3, 3]
        keys = np.floor(w / VOXEL_M).astype(np.int64)
        keys = (keys[:, 0] * 1_000_003 + keys[:, 1]) * 1_000_033 + keys[:, 2]
        r = road[static]
        # The same measure on the ground truth's road: the share a perfect labelling flips
        # (voxels across a road edge, and the ground truth's own changes between scans).
        rg = np.isin(gt, ROAD)[static]
        uk, inv = np.unique(keys, return_inverse=True)
        count = np.bincount(inv, minlength=len(uk))
        shares = [np.bincount(inv, weights=v.astype(float), minlength=len(uk)) / count for v in (r, rg)]
        if prev is not None and int(name) == prev[0] + 1:
            pk = prev[1]
            idx = np.searchsorted(pk, keys)
            idx = np.minimum(idx, len(pk) - 1)
            hit = pk[idx] == keys
            for key, v, share in (("flip", r, prev[2][0]), ("flip_gt", rg, prev[2][1])):
                flips = v[hit] != (share[idx[hit]] >= 0.5)
                c[key] += [int(flips.sum()), int(hit.sum())]
        prev = (int(name), uk, shares)
        c["frames"] += 1
    return c


def summary(c):
    p, r, f = prf(c["road"])[:3]
    d = lambda a: 100.0 * a[0] / a[1] if a[1] else float("nan")
    return {"road_precision": p, "road_recall": r, "road_f1": f, "road_recall_beyond_30m": d(c["far"]),
            "flip_share": d(c["flip"]), "flip_share_ground_truth": d(c["flip_gt"]),
            "moving_labelled_road": d(c["moving"]),
            "frames": c["frames"], "far_road_points": int(c["far"][1]),
            "moving_points": int(c["moving"][1]), "flip_points": int(c["flip"][1])}


def label_both(bin_, seq, work, sensor, k, config=None):
    single, acc = os.path.join(work, "single"), os.path.join(work, f"acc{k}")
    extra = ["--config", config] if config else []
    run([bin_, "label", seq, "--out", single, "--sensor", sensor, "--force"] + extra)
    run([bin_, "label", seq, "--out", acc, "--sensor", sensor, "--accumulate", str(k), "--force"] + extra)
    return single, acc


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--roadlabel", required=True)
    ap.add_argument("--work", required=True)
    ap.add_argument("--seeds", default="test", choices=SEEDS)
    ap.add_argument("--frames", type=int, default=8)
    ap.add_argument("--k", type=int, default=2)
    ap.add_argument("--config", help="a label params TOML for both runs (e.g. an [accumulate] section)")
    ap.add_argument("--moving-cars", type=float, default=5.0)
    ap.add_argument("--families", default="urban,highway")
    ap.add_argument("--sensors", default="hdl-64e,vlp-16")
    ap.add_argument("--kitti")
    ap.add_argument("--json")
    a = ap.parse_args()
    rows = {}
    for sensor in a.sensors.split(","):
        for fam in a.families.split(","):
            tot = {"single": zero(), "acc": zero()}
            for seed in SEEDS[a.seeds]:
                work = os.path.join(a.work, f"{fam}-{sensor}-{seed}")
                run([a.roadlabel, "simulate", "--out", work, "--family", fam, "--sensor", sensor,
                     "--seed", str(seed), "--frames", str(a.frames), "--moving-cars", str(a.moving_cars)])
                seq = os.path.join(work, "sequences", "00")
                single, acc = label_both(a.roadlabel, seq, work, sensor, a.k, a.config)
                names = sorted(f[:-4] for f in os.listdir(os.path.join(seq, "velodyne")))
                add(tot["single"], score_drive(seq, single, names))
                add(tot["acc"], score_drive(seq, acc, names))
            rows[f"{fam} {sensor}"] = {m: summary(c) for m, c in tot.items()}
            rows[f"{fam} {sensor}"]["_counts"] = tot
    if a.kitti:
        work = os.path.join(a.work, "kitti")
        single, acc = label_both(a.roadlabel, a.kitti, work, "hdl-64e", a.k, a.config)
        names = sorted(f[:-6] for f in os.listdir(os.path.join(a.kitti, "labels")))
        rows["semantickitti 00"] = {"single": summary(score_drive(a.kitti, single, names)),
                                    "acc": summary(score_drive(a.kitti, acc, names))}
    print(f"K = {a.k}, seeds {a.seeds} {SEEDS[a.seeds]}, {a.frames} frames, moving cars {a.moving_cars} per 100 m; "
          "%: road P R F1, road recall beyond 30 m, static points flipping, moving points labelled road")
    print("| drive | labels | road P | road R | road F1 | R > 30 m | flips | flips of the ground truth | moving as road |")
    print("|---|---|---:|---:|---:|---:|---:|---:|---:|")
    for name, r in rows.items():
        for m in ("single", "acc"):
            s = r[m]
            lab = "single scan" if m == "single" else f"K = {a.k}"
            print(f"| {name} | {lab} | {s['road_precision']:.1f} | {s['road_recall']:.1f} | {s['road_f1']:.1f} | "
                  f"{s['road_recall_beyond_30m']:.1f} | {s['flip_share']:.2f} | "
                  f"{s['flip_share_ground_truth']:.2f} | {s['moving_labelled_road']:.2f} |")
    if a.json:
        out = {n: {m: v for m, v in r.items() if m != "_counts"} for n, r in rows.items()}
        json.dump(out, open(a.json, "w"), indent=1)


if __name__ == "__main__":
    main()
