#!/usr/bin/env python3
"""The label-quality matrix: roadlabel's labeller and Patchwork++ on simulated scene families.

Usage: label_matrix.py --roadlabel BIN --work DIR --json OUT.json [--seeds test|tuning]
                       [--frames 4] [--quick] [--jobs 2]

For every family x sensor x seed, `roadlabel simulate --family F --sensor S --seed N` writes
FRAMES scans (the family draws the lidar mount: 1.2-2.2 m high, tilted up to 5 degrees); a
copy of the scans with the intensity channel zeroed (what `simulate --zero-intensity` writes:
the same geometry and classes, intensity 0) gives the zero-intensity case. Each is labelled with
`roadlabel label --sensor S` (the preset's mount, never the true one: the labeller must cope)
and with Patchwork++ (pypatchworkpp 1.4, default parameters).

Scoring (scripts/bench_ground.py's rules, the Patchwork++ 2022 protocol): ground = gt 40 44 48
49 60 72 (70, 0, 1 not scored), predicted ground = 40 or 49 (Patchwork++: its ground); road =
gt 40 60 (44, 0, 1 not scored), predicted road = 40 (Patchwork++: its ground). Sidewalk as road
= the share of gt-sidewalk (48) points labelled road (40). Counts are pooled over the frames and
seeds of a row; the pooled lines pool every row, the rows of one intensity, the rows of one family.

Seed sets (docs/protocol.md): tuning = 100-104, test = 200-204; --quick uses the first seed of
the set and 2 frames.
"""
import argparse, json, os, shutil, subprocess, sys, threading, time, tomllib
from concurrent.futures import ThreadPoolExecutor

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
# One set of scoring rules for every script: bench_ground.py's (the eval-labels protocol).
from bench_ground import GROUND, GROUND_SKIP, ROAD, ROAD_SKIP, conf  # noqa: E402
from bench_ground import prf as bench_prf  # noqa: E402

FAMILIES = ["urban", "highway", "rural", "offroad", "hills"]
SENSORS = ["hdl-64e", "vlp-16", "vlp-32c", "os1-64"]
SEEDS = {"tuning": [100, 101, 102, 103, 104], "test": [200, 201, 202, 203, 204],
         "holdout": [300, 301, 302, 303, 304]}
SIDEWALK = 48
# Ground-truth classes whose points labelled road (40) are counted, to show where false road
# comes from: parking, sidewalk, other ground (the offroad track), terrain, anything else.
FALSE_ROAD = {"parking": [44], "sidewalk": [48], "other_ground": [49], "terrain": [72]}


def prf(c):
    """Precision, recall, F1 in percent (0 where undefined): bench_ground's, without IoU."""
    return bench_prf(c)[:3]


def zero_counts():
    # ours ground, ours road, pw ground, pw road: tp fp fn; sidewalk points, of them labelled road
    return {"ours_ground": np.zeros(3, np.int64), "ours_road": np.zeros(3, np.int64),
            "pw_ground": np.zeros(3, np.int64), "pw_road": np.zeros(3, np.int64),
            "sidewalk": np.zeros(2, np.int64), "false_road": np.zeros(len(FALSE_ROAD), np.int64),
            "frames": 0}


def add(a, b):
    for k in a:
        a[k] = a[k] + b[k]


def run(cmd):
    r = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                       env=dict(os.environ, RAYON_NUM_THREADS="1"))
    if r.returncode != 0:
        sys.exit(f"failed ({r.returncode}): {' '.join(cmd)}\n{r.stderr}")


def patchwork():
    """A Patchwork++ with default parameters, its start-up message kept off stdout."""
    import pypatchworkpp
    sys.stdout.flush()
    saved, null = os.dup(1), os.open(os.devnull, os.O_WRONLY)
    os.dup2(null, 1)
    try:
        return pypatchworkpp.patchworkpp(pypatchworkpp.Parameters())
    finally:
        os.dup2(saved, 1)
        os.close(null)
        os.close(saved)


def true_mount(seq):
    """The simulated lidar mount (scene.toml): height m, pitch and roll degrees."""
    with open(os.path.join(seq, "scene.toml"), "rb") as f:
        lidar = tomllib.load(f)["lidar"]
    return [lidar["mount_height"], lidar["tilt_deg"], lidar.get("roll_deg", 0.0)]


def unit(a, family, sensor, seed, pw_lock):
    """Simulate one family/sensor/seed, label it both ways with both methods: counts per
    intensity and the true mount. Patchwork++ adapts its thresholds from scan to scan, so each
    drive (and intensity) gets a fresh one that sees its scans in order."""
    base = os.path.join(a.work, f"{family}_{sensor}_{seed}")
    seq = os.path.join(base, "sim", "sequences", "00")
    run([a.roadlabel, "simulate", "--out", os.path.join(base, "sim"), "--family", family,
         "--sensor", sensor, "--seed", str(seed), "--frames", str(a.frames), "--image", "64x24"])
    names = sorted(f[:-4] for f in os.listdir(os.path.join(seq, "velodyne")) if f.endswith(".bin"))
    zero_dir = os.path.join(base, "zero", "velodyne")
    os.makedirs(zero_dir, exist_ok=True)
    scans = {}
    for n in names:
        s = np.fromfile(os.path.join(seq, "velodyne", n + ".bin"), dtype=np.float32).reshape(-1, 4)
        z = s.copy()
        z[:, 3] = 0.0
        z.tofile(os.path.join(zero_dir, n + ".bin"))
        scans[("present", n)], scans[("zero", n)] = s, z
    gts = {n: np.fromfile(os.path.join(seq, "labels", n + ".label"), dtype=np.uint32) & 0xFFFF
           for n in names}
    out = {}
    for inten, src in [("present", seq), ("zero", os.path.join(base, "zero"))]:
        lab = os.path.join(base, "label_" + inten)
        run([a.roadlabel, "label", src, "--out", lab, "--sensor", sensor, "--force"]
            + a.label_args.split())
        c = zero_counts()
        with pw_lock:
            pw = patchwork()
        for n in names:
            gt, scan = gts[n], scans[(inten, n)]
            p = np.fromfile(os.path.join(lab, "labels", n + ".label"), dtype=np.uint32) & 0xFFFF
            c["ours_ground"] += conf(gt, GROUND, np.isin(p, [40, 49]), GROUND_SKIP)
            c["ours_road"] += conf(gt, ROAD, p == 40, ROAD_SKIP)
            sw = gt == SIDEWALK
            c["sidewalk"] += np.array([sw.sum(), (sw & (p == 40)).sum()], dtype=np.int64)
            c["false_road"] += np.array([(np.isin(gt, v) & (p == 40)).sum()
                                         for v in FALSE_ROAD.values()], dtype=np.int64)
            pw.estimateGround(scan)
            idx = np.asarray(pw.getGroundIndices(), dtype=np.int64)
            g = np.zeros(len(scan), bool)
            g[idx] = True
            c["pw_ground"] += conf(gt, GROUND, g, GROUND_SKIP)
            c["pw_road"] += conf(gt, ROAD, g, ROAD_SKIP)
            c["frames"] += 1
        out[inten] = c
    mount = true_mount(seq)
    if not a.keep:
        shutil.rmtree(base)
    return (family, sensor, seed), out, mount


def row(key, c):
    og, orr, pg, pr = prf(c["ours_ground"]), prf(c["ours_road"]), prf(c["pw_ground"]), prf(c["pw_road"])
    sw = c["sidewalk"]
    sw_road = 100.0 * sw[1] / sw[0] if sw[0] > 0 else None
    return {"family": key[0], "sensor": key[1], "intensity": key[2], "frames": int(c["frames"]),
            "ours": {"ground_p": og[0], "ground_r": og[1], "ground_f1": og[2],
                     "road_p": orr[0], "road_r": orr[1], "road_f1": orr[2],
                     "sidewalk_points": int(sw[0]), "sidewalk_as_road_pct": sw_road},
            "patchworkpp": {"ground_p": pg[0], "ground_r": pg[1], "ground_f1": pg[2],
                            "road_p": pr[0], "road_r": pr[1], "road_f1": pr[2]},
            "false_road_points_by_gt": {k: int(v) for k, v in zip(FALSE_ROAD, c["false_road"])},
            "counts_tp_fp_fn": {k: [int(v) for v in c[k]] for k in
                                ["ours_ground", "ours_road", "pw_ground", "pw_road"]}}


def fmt(r):
    o, p = r["ours"], r["patchworkpp"]
    sw = "-" if o["sidewalk_as_road_pct"] is None else f"{o['sidewalk_as_road_pct']:.1f}"
    return (f"| {r['family']:<8} | {r['sensor']:<7} | {r['intensity']:<7} | {o['ground_p']:5.1f} "
            f"{o['ground_r']:5.1f} {o['ground_f1']:5.1f} | {o['road_p']:5.1f} {o['road_r']:5.1f} "
            f"{o['road_f1']:5.1f} | {sw:>5} | {p['ground_f1']:5.1f} | {p['road_f1']:5.1f} |")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--roadlabel", required=True)
    ap.add_argument("--work", required=True)
    ap.add_argument("--json", required=True)
    ap.add_argument("--seeds", choices=sorted(SEEDS), default="test")
    ap.add_argument("--frames", type=int, default=4)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--keep", action="store_true", help="keep the simulated and labelled folders")
    ap.add_argument("--families", default=",".join(FAMILIES), help="comma-separated subset")
    ap.add_argument("--sensors", default=",".join(SENSORS), help="comma-separated subset")
    ap.add_argument("--label-args", default="", help="extra arguments for `roadlabel label`")
    a = ap.parse_args()
    families, sensors = a.families.split(","), a.sensors.split(",")
    if not set(families) <= set(FAMILIES) or not set(sensors) <= set(SENSORS):
        ap.error(f"families must be among {FAMILIES}, sensors among {SENSORS}")
    seeds = SEEDS[a.seeds][:1] if a.quick else SEEDS[a.seeds]
    if a.quick:
        a.frames = min(a.frames, 2)
    t0 = time.time()
    pw_lock = threading.Lock()
    jobs = [(f, s, n) for f in families for s in sensors for n in seeds]
    totals = {(f, s, i): zero_counts() for f in families for s in sensors for i in ["present", "zero"]}
    mounts = {}
    with ThreadPoolExecutor(max_workers=a.jobs) as ex:
        for (f, s, n), out, mount in ex.map(lambda j: unit(a, *j, pw_lock), jobs):
            mounts[f"{f} {n}"] = mount
            for inten, c in out.items():
                add(totals[(f, s, inten)], c)
    rows = [row(k, c) for k, c in totals.items()]
    pooled = zero_counts()
    for c in totals.values():
        add(pooled, c)
    pooled_rows = [row(("all", "all", "all"), pooled)]
    for inten in ["present", "zero"]:
        p = zero_counts()
        for k, c in totals.items():
            if k[2] == inten:
                add(p, c)
        pooled_rows.append(row(("all", "all", inten), p))
    for fam in families:
        p = zero_counts()
        for k, c in totals.items():
            if k[0] == fam:
                add(p, c)
        pooled_rows.append(row((fam, "all", "all"), p))
    head = ("| family   | sensor  | intens. | ours gP   gR   gF1 | ours rP   rR   rF1 | sw>rd | PW gF1 | PW rF1 |\n"
            "|----------|---------|---------|-------------------|-------------------|-------|--------|--------|")
    print(f"seeds {a.seeds} {seeds}, {a.frames} frames each; ground/road P R F1 in %, "
          f"sw>rd = % of gt sidewalk labelled road; PW = Patchwork++ (defaults)")
    print(head)
    for r in rows:
        print(fmt(r))
    for r in pooled_rows:
        print(fmt(r).replace("| all      | all     |", "| pooled   | all     |"))
    print("(pooled: every row; by intensity; by family over sensors and intensities)")
    print("points labelled road by ground-truth class, per pooled line: "
          + ", ".join(FALSE_ROAD))
    for r in pooled_rows:
        print(f"  {r['family']} {r['intensity']}: {r['false_road_points_by_gt']}")
    print("true mounts (height m / pitch deg / roll deg; the labeller is given its preset's):")
    for k, m in sorted(mounts.items()):
        print(f"  {k}: {m[0]:.2f} / {m[1]:+.1f} / {m[2]:+.1f}")
    wall = time.time() - t0
    print(f"{len(jobs)} simulated drives, {pooled['frames']} labelled scans per method, {wall:.0f} s")
    with open(a.json, "w") as f:
        json.dump({"seeds": a.seeds, "seed_list": seeds, "frames_per_seed": a.frames,
                   "quick": a.quick, "wall_s": wall, "rows": rows, "pooled": pooled_rows,
                   "true_mounts_height_pitch_roll": mounts}, f, indent=1)


if __name__ == "__main__":
    main()
