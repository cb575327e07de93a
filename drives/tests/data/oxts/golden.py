#!/usr/bin/env python3
"""Golden values for drives/tests/oxts.rs, computed independently with numpy from the KITTI raw
development kit's description of convertOxtsToPose (Mercator scale from the first latitude,
earth radius 6378137 m, R = Rz(yaw) Ry(pitch) Rx(roll)), and lidar = T_world_imu inv(T_velo_imu).
Prints each frame's lidar pose in the first frame's lidar frame (4x4, row-major)."""
import numpy as np

PACKETS = [  # lat lon alt roll pitch yaw, as in oxts/data/*.txt of the test
    (49.015003823272, 8.4342971002335, 116.43032836914, 0.035752, 0.00903, -2.1990),
    (49.015000460829, 8.4342865487305, 116.42968750000, 0.036450, 0.00902, -2.1985),
    (49.014996982054, 8.4342756211730, 116.42480468750, 0.037203, 0.00862, -2.1971),
]
R_VI = np.array([9.999976e-01, 7.553071e-04, -2.035826e-03, -7.854027e-04, 9.998898e-01,
                 -1.482298e-02, 2.024406e-03, 1.482454e-02, 9.998881e-01]).reshape(3, 3)
T_VI = np.array([-8.086759e-01, 3.195559e-01, -7.997231e-01])


def rot(axis, a):
    c, s = np.cos(a), np.sin(a)
    if axis == "x":
        return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    if axis == "y":
        return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


er = 6378137.0
scale = np.cos(PACKETS[0][0] * np.pi / 180.0)
velo_imu = np.eye(4)
velo_imu[:3, :3], velo_imu[:3, 3] = R_VI, T_VI
world = []
for lat, lon, alt, r, p, y in PACKETS:
    m = np.eye(4)
    m[:3, :3] = rot("z", y) @ rot("y", p) @ rot("x", r)
    m[:3, 3] = [scale * lon * np.pi * er / 180.0,
                scale * er * np.log(np.tan((90.0 + lat) * np.pi / 360.0)), alt]
    world.append(m @ np.linalg.inv(velo_imu))
inv0 = np.linalg.inv(world[0])
np.set_printoptions(precision=12, suppress=True)
for w in world:
    print(repr((inv0 @ w)[:3].ravel()))
