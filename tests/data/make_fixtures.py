#!/usr/bin/env python3
"""Writes the small test fixtures under tests/data/ (run from the repository root with numpy):

    .venv/bin/python tests/data/make_fixtures.py

- seq/velodyne/000000.bin, seq/labels/000000.label: a crop of SemanticKITTI sequence 00,
  frame 000000 (../shared/data): the points with 0 < x < 8 m and |y| < 6 m (ahead of the car:
  road, sidewalk and curb, parking, a parked car, poles, vegetation), every 8th of them in scan
  order, with their label entries.
- pcd/*.pcd: tiny PCD files laid out the way PCL, ROS drivers and Autoware write them, written
  here byte by byte, independently of the Rust writer. Their point values are printed and used as
  golden values in autolabel/tests/io_pcd.rs.
- ply/*.ply: tiny PLY files (ascii; big-endian binary with double coordinates and a face).

Nothing reads this script at test time.
"""
import os
import struct

import numpy as np

ROOT = os.path.dirname(os.path.abspath(__file__))
DATA = os.path.join(ROOT, "..", "..", "..", "shared", "data")


def write(rel, data):
    path = os.path.join(ROOT, rel)
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "wb") as f:
        f.write(data)
    print(f"{rel}: {len(data)} bytes")


def crop():
    seq = os.path.join(DATA, "semantickitti", "sequences", "00")
    p = np.fromfile(os.path.join(seq, "velodyne", "000000.bin"), dtype="<f4").reshape(-1, 4)
    lab = np.fromfile(os.path.join(seq, "labels", "000000.label"), dtype="<u4")
    assert len(p) == len(lab) == 124668
    m = (p[:, 0] > 0) & (p[:, 0] < 8) & (np.abs(p[:, 1]) < 6)
    idx = np.flatnonzero(m)[::8]
    write("seq/velodyne/000000.bin", p[idx].astype("<f4").tobytes())
    write("seq/labels/000000.label", lab[idx].astype("<u4").tobytes())
    cls = lab[idx] & 0xFFFF
    road = cls == 40
    print("crop points", len(idx), "classes", dict(zip(*np.unique(cls, return_counts=True))))
    print("road", road.sum(), "median road z", np.median(p[idx][road, 2]))
    print("first", p[idx[0]].tolist(), lab[idx[0]], "last", p[idx[-1]].tolist(), lab[idx[-1]])


def lzf_compress(raw):
    """An LZF stream written independently of the Rust code: runs of one repeated byte become
    back references at distance 1, everything else literal runs of up to 32 bytes."""
    out = bytearray()
    lit = bytearray()

    def flush():
        nonlocal lit
        while lit:
            chunk, lit = lit[:32], lit[32:]
            out.append(len(chunk) - 1)
            out.extend(chunk)

    i = 0
    while i < len(raw):
        run = 1
        while i + run < len(raw) and raw[i + run] == raw[i] and run < 265:
            run += 1
        if run >= 4:
            lit.append(raw[i])  # the byte itself, then a reference to it for the rest
            flush()
            n = run - 1  # bytes copied by the reference, distance 1 (offset field 0)
            if n - 2 < 7:
                out.append((n - 2) << 5)
            else:
                out.append(7 << 5)
                out.append(n - 2 - 7)
            out.append(0)
            i += run
        else:
            lit.append(raw[i])
            i += 1
    flush()
    return bytes(out)


def pcd_header(fields, sizes, types, counts, width, height, data, viewpoint="0 0 0 1 0 0 0"):
    j = lambda v: " ".join(str(x) for x in v)
    return (
        "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\n"
        f"FIELDS {j(fields)}\nSIZE {j(sizes)}\nTYPE {j(types)}\nCOUNT {j(counts)}\n"
        f"WIDTH {width}\nHEIGHT {height}\nVIEWPOINT {viewpoint}\nPOINTS {width * height}\nDATA {data}\n"
    ).encode()


def pcd_fixtures():
    # 1. pcl::PointXYZI saved by pcl::io::savePCDFileBinary: 32-byte records with `_` padding.
    pts = [(1.5, -2.25, 0.125, 0.5), (10.0, 0.0, -1.75, 0.0), (-3.0, 4.0, 2.0, 1.0)]
    body = b"".join(struct.pack("<fff4xf12x", *p) for p in pts)
    hdr = pcd_header(["x", "y", "z", "_", "intensity", "_"], [4, 4, 4, 1, 4, 1],
                     ["F", "F", "F", "U", "F", "U"], [1, 1, 1, 4, 1, 12], 3, 1, "binary")
    write("pcd/pcl_xyzi_binary.pcd", hdr + body)
    print("pcl_xyzi", pts)

    # 2. velodyne_pointcloud (ROS) PointXYZIRT through pcl_ros pointcloud_to_pcd, ascii.
    rows = [(2.0, 0.5, -1.5, 12.0, 0, 0.0), (2.1, 0.55, -1.45, 40.0, 15, 0.000125),
            (float("nan"), float("nan"), float("nan"), 0.0, 31, 0.0999)]
    hdr = pcd_header(["x", "y", "z", "intensity", "ring", "time"], [4, 4, 4, 4, 2, 4],
                     ["F", "F", "F", "F", "U", "F"], [1] * 6, 3, 1, "ascii")
    text = "".join(" ".join("nan" if v != v else repr(v) for v in r) + "\n" for r in rows)
    write("pcd/ros_velodyne_ascii.pcd", hdr + text.encode())
    print("ros_velodyne", rows)

    # 3. Organised 4 x 3 cloud with NaN holes (pcl::PointXYZRGB, rgb packed in a float),
    #    binary_compressed (LZF, field by field).
    w, h = 4, 3
    xs = np.array([[c * 0.5 for c in range(w)] for _ in range(h)], dtype="<f4").ravel()
    ys = np.array([[r * 1.0 for _ in range(w)] for r in range(h)], dtype="<f4").ravel()
    zs = np.full(w * h, -1.5, dtype="<f4")
    holes = [1, 6, 11]
    for k in holes:
        xs[k] = ys[k] = zs[k] = np.nan
    rgb = np.frombuffer(np.array([0x00000000] * (w * h - 2) + [0x00FF0000, 0x000000FF], dtype="<u4").tobytes(), dtype="<f4")
    raw = xs.tobytes() + ys.tobytes() + zs.tobytes() + rgb.tobytes()
    comp = lzf_compress(raw)
    hdr = pcd_header(["x", "y", "z", "rgb"], [4, 4, 4, 4], ["F", "F", "F", "F"], [1] * 4, w, h,
                     "binary_compressed")
    write("pcd/organised_nan_compressed.pcd", hdr + struct.pack("<II", len(comp), len(raw)) + comp)
    print("organised", xs.tolist(), ys.tolist(), "holes", holes, "compressed", len(comp), "of", len(raw))

    # 4. ouster-ros PointXYZIRT-like (x y z intensity t reflectivity ring ambient range) with
    #    PCL's padding, binary; t in nanoseconds (uint32), ring uint16.
    pts = [(4.0, -0.5, 0.25, 150.0, 0, 9, 3, 77, 4031), (4.5, -0.6, 0.3, 20.0, 48828, 2, 63, 80, 4540)]
    body = b"".join(struct.pack("<fff4xf IHHH2xI 8x", *p) for p in pts)
    hdr = pcd_header(["x", "y", "z", "_", "intensity", "t", "reflectivity", "ring", "ambient", "_", "range", "_"],
                     [4, 4, 4, 1, 4, 4, 2, 2, 2, 1, 4, 1],
                     ["F", "F", "F", "U", "F", "U", "U", "U", "U", "U", "U", "U"],
                     [1, 1, 1, 4, 1, 1, 1, 1, 1, 2, 1, 8], 2, 1, "binary")
    assert len(body) == 2 * 44
    write("pcd/ouster_binary.pcd", hdr + body)
    print("ouster", pts)

    # 5. Hesai / Autoware PointXYZIRT with an absolute f64 `timestamp`, int8 and int16 extras.
    pts = [(1.0, 2.0, 3.0, 7, 1532402927.5, 5, -3, -300), (1.5, 2.5, 3.5, 200, 1532402927.5001, 6, 4, 1200)]
    body = b"".join(struct.pack("<fffBdHbh", *p) for p in pts)
    hdr = pcd_header(["x", "y", "z", "intensity", "timestamp", "ring", "return_type", "azimuth"],
                     [4, 4, 4, 1, 8, 2, 1, 2], ["F", "F", "F", "U", "F", "U", "I", "I"], [1] * 8, 2, 1,
                     "binary")
    write("pcd/hesai_binary.pcd", hdr + body)
    print("hesai", pts)

    # 6. Broken: an unknown TYPE letter on field `intensity`.
    hdr = pcd_header(["x", "y", "z", "intensity"], [4, 4, 4, 4], ["F", "F", "F", "X"], [1] * 4, 1, 1, "ascii")
    write("pcd/bad_type.pcd", hdr + b"1 2 3 4\n")


def ply_fixtures():
    # Ascii, CloudCompare style (scalar_Intensity, scalar_Label), with a comment.
    pts = [(0.5, 1.5, -1.75, 0.25, 40), (2.0, -1.0, -1.8, 0.75, 48), (-4.0, 3.0, 0.5, 0.0, 10)]
    hdr = ("ply\nformat ascii 1.0\ncomment made by make_fixtures.py\nelement vertex 3\n"
           "property float x\nproperty float y\nproperty float z\nproperty float scalar_Intensity\n"
           "property uint scalar_Label\nend_header\n")
    write("ply/ascii_labels.ply", (hdr + "".join(" ".join(repr(v) for v in p) + "\n" for p in pts)).encode())
    # Big-endian binary, double coordinates, a uchar colour and a face list (skipped).
    pts = [(1.25, -2.5, 0.0625, 10, 20, 30, 7), (3.0, 4.0, -5.0, 1, 2, 3, 8), (0.1, 0.2, 0.3, 0, 0, 0, 9)]
    hdr = ("ply\nformat binary_big_endian 1.0\nelement vertex 3\nproperty double x\nproperty double y\n"
           "property double z\nproperty uchar red\nproperty uchar green\nproperty uchar blue\n"
           "property ushort ring\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n")
    body = b"".join(struct.pack(">dddBBBH", *p) for p in pts) + struct.pack(">Biii", 3, 0, 1, 2)
    write("ply/big_endian_double.ply", hdr.encode() + body)


if __name__ == "__main__":
    crop()
    pcd_fixtures()
    ply_fixtures()
