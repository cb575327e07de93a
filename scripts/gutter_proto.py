#!/usr/bin/env python3
"""Point-level prototype of the gutter stage (autolabel/src/label/gutter.rs), used to choose
its defaults on development seeds before it was written in Rust.

Usage: gutter_proto.py [--kink 0.03] [--window 1.5] [--min-points 80] ... LABEL_DIR...

Each LABEL_DIR is a `roadlabel label` output folder inside a `label_matrix.py --keep` work
folder (its scans and ground truth in ../sim/sequences/00). For the points it labelled road,
per slice of 1 m along x (|x| < 20 m) and per side, the prototype fits a line to the heights
against the lateral distance u within a window inside and outside each hinge (every 0.1 m
from 1 m), finds where the outer cross slope exceeds the inner by `kink` and the outer line
stands `rise` above the inner's extension, and relabels the road points beyond the sharpest
such hinge that stand more than `keep` above the inner line. Heights are levelled by a plane
through the road points within 15 m (the Rust stage takes the labeller's levelled heights
above the road surface's grade). It prints, pooled over the folders, road F1 and the share
of ground-truth sidewalk labelled road before and after.

Development seeds 105-114 (urban, every sensor; `--seeds` as in label_matrix.py, drawn with
`roadlabel simulate --seed N`) are neither tuning, test nor held-out seeds.
"""
import argparse, glob, os

import numpy as np

ROAD, SIDEWALK, UNSCORED = [40, 60], 48, [0, 1]


def line(u, h, hinge):
    a = np.c_[np.ones_like(u), u - hinge]
    c, *_ = np.linalg.lstsq(a, h, rcond=None)
    return c  # height at the hinge, slope


def cut(xyz, road, a):
    """Points of `road` (mask) beyond a gutter."""
    out = np.zeros(len(xyz), bool)
    x, y, z = xyz.T
    near = road & (np.hypot(x, y) < 15)
    if near.sum() > 50:
        c, *_ = np.linalg.lstsq(np.c_[np.ones(near.sum()), x[near], y[near]], z[near], rcond=None)
        z = z - (c[0] + c[1] * x + c[2] * y)
    for k in np.arange(-20, 20, 1.0):
        for side in (1, -1):
            idx = np.where(road & (x >= k) & (x < k + 1) & (side * y >= 0))[0]
            if len(idx) < 10:
                continue
            u, h = side * y[idx], z[idx]
            best, first = None, None
            for hinge in np.arange(a.from_m, u.max() - 0.3, 0.1):
                if first is not None and hinge > first + 0.8:
                    break
                i = (u >= hinge - a.window) & (u <= hinge)
                j = (u > hinge) & (u <= hinge + a.window)
                if i.sum() < a.min_points or j.sum() < a.min_points:
                    continue
                c1, c2 = line(u[i], h[i], hinge), line(u[j], h[j], hinge)
                kink = c2[1] - c1[1]
                rise = (c2[0] + c2[1] * a.window) - (c1[0] + c1[1] * a.window)
                if kink >= a.kink and rise >= a.rise:
                    first = hinge if first is None else first
                    if best is None or kink > best[0]:
                        best = (kink, hinge, c1, c2)
            if best is None:
                continue
            _, hinge, c1, c2 = best
            if abs(c1[1]) > a.max_slope or abs(c2[1]) > a.max_outer_slope:
                continue
            beyond = (u > hinge) & (h - (c1[0] + c1[1] * (u - hinge)) > a.keep)
            out[idx[beyond]] = True
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("labels", nargs="+", help="label output folders (globs allowed)")
    ap.add_argument("--kink", type=float, default=0.03)
    ap.add_argument("--rise", type=float, default=0.015)
    ap.add_argument("--window", type=float, default=1.5)
    ap.add_argument("--min-points", type=int, default=80)
    ap.add_argument("--keep", type=float, default=0.005)
    ap.add_argument("--max-slope", type=float, default=0.08)
    ap.add_argument("--max-outer-slope", type=float, default=0.05)
    ap.add_argument("--from-m", type=float, default=1.0)
    a = ap.parse_args()
    t = dict.fromkeys(["gt", "tp0", "fp0", "tp1", "fp1", "sw", "sw0", "sw1"], 0)
    folders = sorted(f for pat in a.labels for f in glob.glob(pat))
    for lab in folders:
        seq = os.path.join(os.path.dirname(lab), "sim", "sequences", "00")
        for f in sorted(os.listdir(os.path.join(lab, "labels"))):
            n = f[:-6]
            xyz = np.fromfile(f"{seq}/velodyne/{n}.bin", np.float32).reshape(-1, 4)[:, :3]
            gt = np.fromfile(f"{seq}/labels/{n}.label", np.uint32) & 0xFFFF
            before = (np.fromfile(f"{lab}/labels/{f}", np.uint32) & 0xFFFF) == 40
            after = before & ~cut(xyz, before, a)
            road, scored = np.isin(gt, ROAD), ~np.isin(gt, UNSCORED)
            t["gt"] += road.sum()
            t["sw"] += (gt == SIDEWALK).sum()
            for k, lab_road in (("0", before), ("1", after)):
                t["tp" + k] += (road & lab_road).sum()
                t["fp" + k] += (~road & scored & lab_road).sum()
                t["sw" + k] += ((gt == SIDEWALK) & lab_road).sum()
    f1 = lambda k: 200 * t["tp" + k] / max(2 * t["tp" + k] + t["fp" + k] + t["gt"] - t["tp" + k], 1)
    sw = lambda k: 100 * t["sw" + k] / max(t["sw"], 1)
    print(f"{len(folders)} folders: road F1 {f1('0'):.2f} -> {f1('1'):.2f}, "
          f"sidewalk labelled road {sw('0'):.1f} % -> {sw('1'):.1f} %")


if __name__ == "__main__":
    main()
