"""Golden values of drives/tests/layouts.rs, from numpy only (no roadlabel code).

Run: /work/main/.venv-bench/bin/python drives/tests/data/make_golden.py ../shared/data
Writes nuscenes/v1.0-mini/*.json (the v1.0 tables of the one nuScenes sample, made consistent
with its calib.json) and prints the golden pixels pasted into layouts.rs.
"""
import json, sys, os
import numpy as np

D = sys.argv[1]
HERE = os.path.dirname(os.path.abspath(__file__))

def pick(uvd, w, h, n=8, step=997):
    """First n points (every step-th) in front, inside the image, not within 1e-3 px of a pixel border."""
    out = []
    for i in range(0, uvd.shape[0], step):
        u, v, d = uvd[i]
        if d < 0.1:  # roadlabel's default min depth is below this; stay clear of it
            continue
        c, r = np.floor(u + 0.5), np.floor(v + 0.5)
        if not (0 <= c < w and 0 <= r < h):
            continue
        if min(abs((u + 0.5) % 1), abs(1 - (u + 0.5) % 1), abs((v + 0.5) % 1), abs(1 - (v + 0.5) % 1)) < 1e-3:
            continue
        out.append((i, int(c), int(r)))
        if len(out) == n:
            break
    return out

def kv(path):
    m = {}
    for line in open(path):
        if ':' not in line:
            continue
        k, v = line.split(':', 1)
        try:
            m[k.strip()] = np.array([float(x) for x in v.split()])
        except ValueError:
            pass
    return m

# KITTI raw (and the MCAP bag written from the same frame): P_rect_02 @ R_rect_00 @ [R|T] @ x
cc = kv(f"{D}/kitti-raw/2011_09_26/calib_cam_to_cam.txt")
vc = kv(f"{D}/kitti-raw/2011_09_26/calib_velo_to_cam.txt")
T = np.eye(4); T[:3, :3] = vc['R'].reshape(3, 3); T[:3, 3] = vc['T']
R = np.eye(4); R[:3, :3] = cc['R_rect_00'].reshape(3, 3)
P = cc['P_rect_02'].reshape(3, 4)
pts = np.fromfile(f"{D}/kitti-raw/2011_09_26/frame/velodyne_front_half.bin", dtype=np.float32).reshape(-1, 4)
X = np.c_[pts[:, :3].astype(np.float64), np.ones(len(pts))]
y = (P @ R @ T @ X.T).T
uvd = np.c_[y[:, 0] / y[:, 2], y[:, 1] / y[:, 2], y[:, 2]]
w, h = cc['S_rect_02'].astype(int)
print("KITTI_RAW_IMAGE_02", pick(uvd, w, h))

# nuScenes: K @ lidar2cam @ x of calib.json; the tables below reproduce lidar2cam through
# calibrated_sensor and ego_pose.
cj = json.load(open(f"{D}/nuscenes/calib.json"))
l2e = np.array(cj['lidar_points']['lidar2ego']); e2g = np.array(cj['ego2global'])
def quat(Rm):
    # rotation matrix -> [w, x, y, z] (Shepperd's method)
    t = np.trace(Rm)
    if t > 0:
        s = np.sqrt(t + 1) * 2; w = s / 4
        x = (Rm[2, 1] - Rm[1, 2]) / s; y = (Rm[0, 2] - Rm[2, 0]) / s; z = (Rm[1, 0] - Rm[0, 1]) / s
    else:
        i = np.argmax(np.diag(Rm))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = np.sqrt(1 + Rm[i, i] - Rm[j, j] - Rm[k, k]) * 2
        q = np.zeros(4)
        q[0] = (Rm[k, j] - Rm[j, k]) / s; q[1 + i] = s / 4
        q[1 + j] = (Rm[j, i] + Rm[i, j]) / s; q[1 + k] = (Rm[k, i] + Rm[i, k]) / s
        w, x, y, z = q
    q = np.array([w, x, y, z]); return (q / np.linalg.norm(q)).tolist()
def orth(M):
    u, _, vt = np.linalg.svd(M[:3, :3]); return u @ vt
sensor, cs, ego, sd = [], [], [], []
sample_tok = "sample0"
lidar_file = cj['lidar_points']['lidar_path']
ts_l = int(lidar_file.split('__')[-1].split('.')[0])
sensor.append(dict(token="s_lidar", channel="LIDAR_TOP", modality="lidar"))
cs.append(dict(token="cs_lidar", sensor_token="s_lidar", translation=l2e[:3, 3].tolist(), rotation=quat(orth(l2e)), camera_intrinsic=[]))
ego.append(dict(token="ep_lidar", timestamp=ts_l, translation=e2g[:3, 3].tolist(), rotation=quat(orth(e2g))))
sd.append(dict(token="sd_lidar", sample_token=sample_tok, ego_pose_token="ep_lidar", calibrated_sensor_token="cs_lidar",
               filename=f"samples/LIDAR_TOP/{lidar_file}", fileformat="pcd", is_key_frame=True, timestamp=ts_l,
               width=0, height=0, prev="", next=""))
# Rebuild every matrix from its quaternion, as a reader does, so the golden uses what the tables hold.
def rt(t, q):
    w, x, y, z = q
    Rm = np.array([[1-2*(y*y+z*z), 2*(x*y-z*w), 2*(x*z+y*w)], [2*(x*y+z*w), 1-2*(x*x+z*z), 2*(y*z-x*w)], [2*(x*z-y*w), 2*(y*z+x*w), 1-2*(x*x+y*y)]])
    M = np.eye(4); M[:3, :3] = Rm; M[:3, 3] = t; return M
L2E = rt(cs[0]['translation'], cs[0]['rotation']); E2G = rt(ego[0]['translation'], ego[0]['rotation'])
scan = np.fromfile(f"{D}/nuscenes/{lidar_file}", dtype=np.float32).reshape(-1, 5)
Xn = np.c_[scan[:, :3].astype(np.float64), np.ones(len(scan))]
golden = {}
for n, (name, c) in enumerate(cj['images'].items()):
    c2e = np.array(c['cam2ego']); l2c = np.array(c['lidar2cam'])
    # lidar2cam = inv(c2e) inv(e2g_cam) e2g l2e  =>  e2g_cam = e2g l2e inv(l2c) inv(c2e)
    e2g_cam = e2g @ l2e @ np.linalg.inv(l2c) @ np.linalg.inv(c2e)
    ts = int(round(c['timestamp'] * 1e6)) if 'timestamp' in c else ts_l
    sensor.append(dict(token=f"s_{n}", channel=name, modality="camera"))
    cs.append(dict(token=f"cs_{n}", sensor_token=f"s_{n}", translation=c2e[:3, 3].tolist(), rotation=quat(orth(c2e)), camera_intrinsic=c['cam2img']))
    ego.append(dict(token=f"ep_{n}", timestamp=ts, translation=e2g_cam[:3, 3].tolist(), rotation=quat(orth(e2g_cam))))
    sd.append(dict(token=f"sd_{n}", sample_token=sample_tok, ego_pose_token=f"ep_{n}", calibrated_sensor_token=f"cs_{n}",
                   filename=f"samples/{name}/{c['img_path']}", fileformat="jpg", is_key_frame=True, timestamp=ts,
                   width=1600, height=900, prev="", next=""))
    C2E = rt(cs[-1]['translation'], cs[-1]['rotation']); EG = rt(ego[-1]['translation'], ego[-1]['rotation'])
    M = np.linalg.inv(C2E) @ np.linalg.inv(EG) @ E2G @ L2E
    assert np.abs(M - l2c).max() < 1e-5, (name, np.abs(M - l2c).max())
    K = np.array(c['cam2img'])
    y = (K @ M[:3] @ Xn.T).T
    golden[name] = pick(np.c_[y[:, 0] / y[:, 2], y[:, 1] / y[:, 2], y[:, 2]], 1600, 900, n=4)
for name, g in golden.items():
    print("NUSCENES", name, g)
sample = [dict(token=sample_tok, timestamp=ts_l, scene_token="scene0", prev="", next="")]
out = os.path.join(HERE, "nuscenes", "v1.0-mini")
for tname, rows in [("sample", sample), ("sample_data", sd), ("calibrated_sensor", cs), ("ego_pose", ego), ("sensor", sensor)]:
    with open(os.path.join(out, f"{tname}.json"), "w") as f:
        json.dump(rows, f, indent=1)

# KITTI-360 (synthetic layout, real numbers): perspective.txt = the KITTI raw calib_cam_to_cam
# lines; calib_cam_to_velo.txt = inv([R|T] of calib_velo_to_cam) as 12 numbers;
# calib_cam_to_pose.txt `image_00:` = CAM_TO_POSE below; poses.txt frames 0 and 1 = POSE0, POSE1.
C2V = np.linalg.inv(T)
P0 = cc['P_rect_00'].reshape(3, 4)
y = (P0 @ R @ T @ X.T).T
uvd = np.c_[y[:, 0] / y[:, 2], y[:, 1] / y[:, 2], y[:, 2]]
w0, h0 = cc['S_rect_00'].astype(int)
print("KITTI360_IMAGE_00", pick(uvd, w0, h0))
def rz(a, t):
    c, s = np.cos(a), np.sin(a); M = np.eye(4); M[:3, :3] = [[c, -s, 0], [s, c, 0], [0, 0, 1]]; M[:3, 3] = t; return M
CAM_TO_POSE = rz(0.0, [1.5, 0.0, 1.0]) @ np.array([[0, 0, 1, 0], [-1, 0, 0, 0], [0, -1, 0, 0], [0, 0, 0, 1.0]])
POSE0 = rz(0.3, [100.0, 200.0, 5.0]); POSE1 = rz(0.35, [102.0, 201.0, 5.1])
TPV = CAM_TO_POSE @ np.linalg.inv(C2V)
rel = np.linalg.inv(POSE0 @ TPV) @ (POSE1 @ TPV)
print("KITTI360_REL_POSE_1_T", rel[:3, 3].tolist())
print("C2V", " ".join(f"{v:.17g}" for v in C2V[:3].ravel()))
print("CAM_TO_POSE", " ".join(f"{v:.17g}" for v in CAM_TO_POSE[:3].ravel()))
print("POSE0", " ".join(f"{v:.17g}" for v in POSE0[:3].ravel()))
print("POSE1", " ".join(f"{v:.17g}" for v in POSE1[:3].ravel()))
