"""The ROS 2 bag `python.mcap` of drives/tests/mcap_python.rs, written by the Python
`mcap-ros2-support` package (its public writer API only), and the raw data it holds.

Run (from the repository root, with a venv holding mcap-ros2-support and numpy):
    /work/venv-mcap/bin/python drives/tests/data/mcap_python/make_bag.py

Writes beside this script:
- python.mcap: /tf_static (tf2_msgs/msg/TFMessage), /cam2/camera_info
  (sensor_msgs/msg/CameraInfo), /velodyne_points (sensor_msgs/msg/PointCloud2, two messages
  0.1 s apart, the same cloud), /cam2/image_raw (sensor_msgs/msg/Image rgb8, 0.02 s after the
  first scan).
- points.bin: the cloud as KITTI .bin (float32 x, y, z, intensity per point).
- image.png: the image (8-bit RGB, written with zlib here; no imaging package).
- expected.json: K, T_cam_lidar (numpy, from the transforms written) and golden pixels
  `(point index, column, row)` with column = floor(u + 0.5), row = floor(v + 0.5).
Everything is deterministic (fixed RNG seed, fixed stamps): a rerun gives the same bytes.
"""
import json
import os
import struct
import zlib

import numpy as np
from mcap_ros2.writer import Writer

HERE = os.path.dirname(os.path.abspath(__file__))

SEP = "=" * 80 + "\n"


def msgdef(main, deps):
    """A ROS 2 concatenated message definition: the main type's text, then each dependency."""
    return main + "".join(f"{SEP}MSG: {name}\n{text}" for name, text in deps)


TIME = "int32 sec\nuint32 nanosec\n"
HEADER = "builtin_interfaces/Time stamp\nstring frame_id\n"
POINTFIELD = """uint8 INT8    = 1
uint8 UINT8   = 2
uint8 INT16   = 3
uint8 UINT16  = 4
uint8 INT32   = 5
uint8 UINT32  = 6
uint8 FLOAT32 = 7
uint8 FLOAT64 = 8
string name
uint32 offset
uint8  datatype
uint32 count
"""
POINTCLOUD2 = """std_msgs/Header header
uint32 height
uint32 width
PointField[] fields
bool    is_bigendian
uint32  point_step
uint32  row_step
uint8[] data
bool is_dense
"""
IMAGE = """std_msgs/Header header
uint32 height
uint32 width
string encoding
uint8 is_bigendian
uint32 step
uint8[] data
"""
REGION = "uint32 x_offset\nuint32 y_offset\nuint32 height\nuint32 width\nbool do_rectify\n"
CAMERA_INFO = """std_msgs/Header header
uint32 height
uint32 width
string distortion_model
float64[] d
float64[9]  k
float64[9]  r
float64[12] p
uint32 binning_x
uint32 binning_y
RegionOfInterest roi
"""
TF_MESSAGE = "geometry_msgs/TransformStamped[] transforms\n"
TRANSFORM_STAMPED = "std_msgs/Header header\nstring child_frame_id\nTransform transform\n"
TRANSFORM = "Vector3 translation\nQuaternion rotation\n"
VECTOR3 = "float64 x\nfloat64 y\nfloat64 z\n"
QUATERNION = "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n"

HDR_DEPS = [("std_msgs/Header", HEADER), ("builtin_interfaces/Time", TIME)]

# Stamps: those of drives/tests/layouts.rs fn write_bag.
T0 = 1_317_042_145_964_389_445
N = 500
W, H = 64, 48
FX, FY, CX, CY = 60.0, 58.0, 31.5, 23.5


def header(t, frame):
    return {"stamp": {"sec": t // 10**9, "nanosec": t % 10**9}, "frame_id": frame}


def cloud():
    """500 points in front of the lidar, float32; ring and time as a Velodyne driver adds."""
    rng = np.random.default_rng(20240601)
    x = rng.uniform(4.0, 30.0, N)
    y = rng.uniform(-8.0, 8.0, N)
    z = rng.uniform(-1.8, 1.0, N)
    i = rng.uniform(0.0, 1.0, N)
    pts = np.stack([x, y, z, i], axis=1).astype(np.float32)
    ring = (np.arange(N) % 32).astype(np.uint16)
    t = (np.arange(N) * 1e-4).astype(np.float32)
    return pts, ring, t


def cloud_data(pts, ring, t):
    """A 32-byte point like velodyne_pointcloud's: x y z at 0 4 8, 4 bytes of padding,
    intensity at 16, ring (uint16) at 20, 2 bytes of padding, time at 24, 4 bytes of padding."""
    rec = np.zeros(
        N,
        dtype=np.dtype(
            {
                "names": ["x", "y", "z", "intensity", "ring", "time"],
                "formats": ["<f4", "<f4", "<f4", "<f4", "<u2", "<f4"],
                "offsets": [0, 4, 8, 16, 20, 24],
                "itemsize": 32,
            }
        ),
    )
    for k, name in enumerate(["x", "y", "z", "intensity"]):
        rec[name] = pts[:, k]
    rec["ring"] = ring
    rec["time"] = t
    fields = [
        {"name": n, "offset": o, "datatype": d, "count": 1}
        for n, o, d in [
            ("x", 0, 7),
            ("y", 4, 7),
            ("z", 8, 7),
            ("intensity", 16, 7),
            ("ring", 20, 4),
            ("time", 24, 7),
        ]
    ]
    return fields, rec.tobytes()


def image():
    """A 64 x 48 RGB pattern: red by column, green by row, blue a checkerboard."""
    c, r = np.meshgrid(np.arange(W), np.arange(H))
    img = np.stack(
        [(c * 4) % 256, (r * 5) % 256, np.where((c // 8 + r // 8) % 2 == 0, 200, 30)], axis=2
    )
    return img.astype(np.uint8)


def write_png(path, img):
    def chunk(kind, data):
        return (
            struct.pack(">I", len(data))
            + kind
            + data
            + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)
        )

    h, w, _ = img.shape
    raw = b"".join(b"\x00" + img[y].tobytes() for y in range(h))
    with open(path, "wb") as f:
        f.write(b"\x89PNG\r\n\x1a\n")
        f.write(chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0)))
        f.write(chunk(b"IDAT", zlib.compress(raw, 9)))
        f.write(chunk(b"IEND", b""))


def quat_xyzw(R):
    """Quaternion (x, y, z, w) of a rotation matrix (w >= 0 branch is enough here)."""
    w = np.sqrt(max(0.0, 1.0 + np.trace(R))) / 2
    x = (R[2, 1] - R[1, 2]) / (4 * w)
    y = (R[0, 2] - R[2, 0]) / (4 * w)
    z = (R[1, 0] - R[0, 1]) / (4 * w)
    return [float(x), float(y), float(z), float(w)]


def iso(R, t):
    m = np.eye(4)
    m[:3, :3] = R
    m[:3, 3] = t
    return m


def main():
    pts, ring, t = cloud()
    img = image()
    pts.tofile(os.path.join(HERE, "points.bin"))
    write_png(os.path.join(HERE, "image.png"), img)

    # base_link -> velodyne: 0.3 m forward, 1.7 m up, yawed 10 degrees.
    a = np.radians(10.0)
    R_bv = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])
    t_bv = [0.3, 0.0, 1.7]
    # base_link -> cam2_optical: 0.5 m forward, 0.1 m left, 1.6 m up, optical axes
    # (z forward = base x, x right = base -y, y down = base -z), pitched down 2 degrees.
    R_opt = np.array([[0, 0, 1], [-1, 0, 0], [0, -1, 0]], dtype=float)
    p = np.radians(2.0)
    R_pitch = np.array([[np.cos(p), 0, np.sin(p)], [0, 1, 0], [-np.sin(p), 0, np.cos(p)]])
    R_bc = R_pitch @ R_opt
    t_bc = [0.5, 0.1, 1.6]
    q_bv, q_bc = quat_xyzw(R_bv), quat_xyzw(R_bc)

    def tf(child, t, q):
        return {
            "header": header(0, "base_link"),
            "child_frame_id": child,
            "transform": {
                "translation": dict(zip("xyz", t)),
                "rotation": dict(zip("xyzw", q)),
            },
        }

    K = [FX, 0.0, CX, 0.0, FY, CY, 0.0, 0.0, 1.0]
    info = {
        "header": header(T0, "cam2_optical"),
        "height": H,
        "width": W,
        "distortion_model": "plumb_bob",
        "d": [0.0] * 5,
        "k": K,
        "r": [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
        "p": [FX, 0.0, CX, 0.0, 0.0, FY, CY, 0.0, 0.0, 0.0, 1.0, 0.0],
        "binning_x": 0,
        "binning_y": 0,
        "roi": {"x_offset": 0, "y_offset": 0, "height": 0, "width": 0, "do_rectify": False},
    }
    fields, data = cloud_data(pts, ring, t)

    def pc(stamp):
        return {
            "header": header(stamp, "velodyne"),
            "height": 1,
            "width": N,
            "fields": fields,
            "is_bigendian": False,
            "point_step": 32,
            "row_step": 32 * N,
            "data": data,
            "is_dense": True,
        }

    with open(os.path.join(HERE, "python.mcap"), "wb") as f:
        w = Writer(f)
        s_tf = w.register_msgdef(
            "tf2_msgs/msg/TFMessage",
            msgdef(
                TF_MESSAGE,
                [("geometry_msgs/TransformStamped", TRANSFORM_STAMPED)]
                + HDR_DEPS
                + [
                    ("geometry_msgs/Transform", TRANSFORM),
                    ("geometry_msgs/Vector3", VECTOR3),
                    ("geometry_msgs/Quaternion", QUATERNION),
                ],
            ),
        )
        s_info = w.register_msgdef(
            "sensor_msgs/msg/CameraInfo",
            msgdef(CAMERA_INFO, HDR_DEPS + [("sensor_msgs/RegionOfInterest", REGION)]),
        )
        s_pc = w.register_msgdef(
            "sensor_msgs/msg/PointCloud2",
            msgdef(POINTCLOUD2, HDR_DEPS + [("sensor_msgs/PointField", POINTFIELD)]),
        )
        s_img = w.register_msgdef("sensor_msgs/msg/Image", msgdef(IMAGE, HDR_DEPS))
        seq = iter(range(1, 100))

        def put(topic, schema, msg, stamp):
            w.write_message(topic, schema, msg, log_time=stamp, publish_time=stamp, sequence=next(seq))

        put(
            "/tf_static",
            s_tf,
            {"transforms": [tf("velodyne", t_bv, q_bv), tf("cam2_optical", t_bc, q_bc)]},
            T0,
        )
        put("/cam2/camera_info", s_info, info, T0)
        put("/velodyne_points", s_pc, pc(T0), T0)
        t_img = T0 + 20_000_000
        put(
            "/cam2/image_raw",
            s_img,
            {
                "header": header(t_img, "cam2_optical"),
                "height": H,
                "width": W,
                "encoding": "rgb8",
                "is_bigendian": 0,
                "step": 3 * W,
                "data": img.tobytes(),
            },
            t_img,
        )
        put("/velodyne_points", s_pc, pc(T0 + 100_000_000), T0 + 100_000_000)
        w.finish()

    # What the reader must find: T_cam_lidar = inv(T_base_cam) T_base_velo, and pixels.
    T = np.linalg.inv(iso(R_bc, t_bc)) @ iso(R_bv, t_bv)
    Km = np.array(K).reshape(3, 3)
    cam = (T[:3, :3] @ pts[:, :3].astype(np.float64).T).T + T[:3, 3]
    golden = []
    for i in range(N):
        u, v, d = *(Km @ cam[i])[:2] / cam[i, 2], cam[i, 2]
        c, r = np.floor(u + 0.5), np.floor(v + 0.5)
        frac = [(u + 0.5) % 1, (v + 0.5) % 1]
        if d > 0.1 and 0 <= c < W and 0 <= r < H and min(min(f, 1 - f) for f in frac) > 1e-3:
            golden.append([i, int(c), int(r)])
    expected = {
        "k": K,
        "t_cam_lidar": T.tolist(),
        "tf_xyzw": {"velodyne": [t_bv, q_bv], "cam2_optical": [t_bc, q_bc]},
        "golden": golden[:12],
    }
    with open(os.path.join(HERE, "expected.json"), "w") as f:
        json.dump(expected, f, indent=1)
        f.write("\n")
    print(f"python.mcap {os.path.getsize(os.path.join(HERE, 'python.mcap'))} bytes, "
          f"{len(golden)} points in the image")


if __name__ == "__main__":
    main()
