#!/usr/bin/env python3
"""How far one laser's points spread in elevation tangent, and how far apart the lasers lie.

Usage: ring_spread.py SCAN.bin [SCAN.bin ...]   (KITTI .bin, x y z intensity as float32)

The measurement behind `roughness::RING_TANGENT`. The lasers are recovered from the scan's
order (a new laser where the azimuth wraps from +pi to -pi); ground-like points (z < -1 m,
beyond 4 m) are grouped by laser, 1.5 degrees of azimuth and 1 m of range, and each group's
span of elevation tangent z / hypot(x, y) is taken (groups of 4 points or more). Printed per
scan: the lasers recovered, the 99th and 99.9th percentile of the spans, and the three
smallest gaps between the lasers' median tangents.
"""
import sys

import numpy as np

for f in sys.argv[1:]:
    s = np.fromfile(f, np.float32).reshape(-1, 4)
    x, y, z = (s[:, k].astype(float) for k in range(3))
    az, r = np.arctan2(y, x), np.hypot(x, y)
    e = z / r
    ring = np.cumsum(np.r_[0, (np.diff(az) < -np.pi).astype(int)])
    key = (ring * 10000 + np.floor((az + np.pi) / np.radians(1.5)).astype(int)) * 1000
    key += np.floor(r).astype(int)
    ok = (r > 4) & (z < -1.0)
    k, ee = key[ok], e[ok]
    order = np.argsort(k, kind="stable")
    k, ee = k[order], ee[order]
    starts = np.r_[0, np.nonzero(np.diff(k))[0] + 1, len(k)]
    spans = np.array([ee[a:b].max() - ee[a:b].min()
                      for a, b in zip(starts[:-1], starts[1:]) if b - a >= 4])
    med = np.array([np.median(e[(ring == q) & ok]) for q in range(ring.max() + 1)
                    if ((ring == q) & ok).sum() > 50])
    gaps = np.sort(np.diff(np.sort(med)))
    print(f"{f}: lasers {ring.max() + 1}, span p99 {np.percentile(spans, 99):.5f} "
          f"p99.9 {np.percentile(spans, 99.9):.5f}, smallest gaps {gaps[:3].round(4)}")
