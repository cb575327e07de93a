#!/usr/bin/env python3
"""The column plane of `autolabel::accumulate::align`, written again in numpy, on pairs of
SemanticKITTI 00 frames 3-5 (the shared poses; frames 0-2 are the ones the floors score):
how many columns it rests on, its scatter (median absolute residual) and its reach (the most it
shifts a point within 40 m). These set `MAX_SCATTER_M` and `MAX_SHIFT_M`.

Usage: .venv-bench/bin/python scripts/align_scatter.py [SEQ]  (default ../shared/data/semantickitti/sequences/00)
"""
import os, sys
import numpy as np
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import accumulate_floors as af
seq = sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(os.path.abspath(__file__)), '../../shared/data/semantickitti/sequences/00')
P = af.lidar_poses(seq)
def cols(q):
    r2 = q[:, 0]**2 + q[:, 1]**2
    m = (r2 >= 64) & (r2 < 1600)
    i = np.floor((q[m, 0] + 40)).astype(int); j = np.floor((q[m, 1] + 40)).astype(int)
    ok = (i >= 0) & (i < 80) & (j >= 0) & (j < 80)
    k = i[ok] * 80 + j[ok]; z = q[m, 2][ok]
    mn = np.full(6400, np.inf); np.minimum.at(mn, k, z)
    cnt = np.bincount(k, minlength=6400)
    return mn, cnt
def load(n): return np.fromfile(f'{seq}/velodyne/{n:06d}.bin', np.float32).reshape(-1, 4)[:, :3].astype(np.float64)
for c, k in [(3, 4), (4, 3), (4, 5), (5, 4), (3, 5), (5, 3)]:
    own = load(c); nb = load(k)
    T = np.linalg.inv(P[c]) @ P[k]
    q = nb @ T[:3, :3].T + T[:3, 3]
    (mo, co), (mn, cn) = cols(own), cols(q)
    fin = np.isfinite(mo)
    ground = np.median(mo[fin])
    sel = (np.minimum(co, cn) >= 4) & fin & np.isfinite(mn) & (np.abs(mo - ground) <= 0.3)
    kk = np.nonzero(sel)[0]
    x = (kk // 80 + 0.5) - 40; y = (kk % 80 + 0.5) - 40; d = mn[kk] - mo[kk]
    keep = np.ones(len(d), bool)
    for _ in range(5):
        A = np.stack([np.ones(keep.sum()), x[keep], y[keep]], 1)
        p = np.linalg.lstsq(A, d[keep], rcond=None)[0]
        res = d - (p[0] + p[1] * x + p[2] * y)
        mad = np.median(np.abs(res[keep]))
        keep = np.abs(res) <= 3 * 1.4826 * max(mad, 1e-4)
    reach = abs(p[0]) + 40 * np.hypot(p[1], p[2])
    print(f'centre {c} neighbour {k}: columns {sel.sum()} scatter {100*mad:.2f} cm reach {100*reach:.1f} cm')
