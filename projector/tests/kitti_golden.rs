//! Exactness on the real KITTI object frames: with the occlusion filter off and no labels, the
//! marked pixels equal an independent numpy computation.

use std::path::{Path, PathBuf};

use projector::{project_frame, ProjectParams};

fn data() -> Option<PathBuf> {
    let p = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../shared/data"));
    if p.is_dir() {
        Some(p)
    } else {
        eprintln!("skipped: ../shared/data not found");
        None
    }
}

/// FNV-1a 64 over the little-endian u32 bytes of the sorted pixel indices `row * width + col`.
fn fnv1a(indices: &[u32]) -> u64 {
    let mut h: u64 = 0xcbf29ce484222325;
    for b in indices.iter().flat_map(|i| i.to_le_bytes()) {
        h ^= b as u64;
        h = h.wrapping_mul(0x100000001b3);
    }
    h
}

// Golden values, generated once with numpy 2 (`/work/main/.venv/bin/python`):
//
//     import numpy as np
//     from PIL import Image
//     base = '/work/shared/data/kitti-object/training'
//     def fnv(b):
//         h = 0xcbf29ce484222325
//         for x in b:
//             h ^= x; h = (h * 0x100000001b3) & 0xFFFFFFFFFFFFFFFF
//         return h
//     for f in range(6):
//         fr = '%06d' % f
//         cal = {}
//         for line in open(f'{base}/calib/{fr}.txt'):
//             if ':' in line:
//                 k, v = line.split(':', 1); cal[k] = np.array([float(x) for x in v.split()])
//         P2 = cal['P2'].reshape(3, 4)
//         R0 = np.eye(4); R0[:3, :3] = cal['R0_rect'].reshape(3, 3)
//         Tr = np.eye(4); Tr[:3, :] = cal['Tr_velo_to_cam'].reshape(3, 4)
//         pts = np.fromfile(f'{base}/velodyne/{fr}.bin', dtype=np.float32).reshape(-1, 4)
//         W, H = Image.open(f'{base}/image_2/{fr}.png').size
//         X = np.hstack([pts[:, :3].astype(np.float64), np.ones((len(pts), 1))])
//         y = (P2 @ R0 @ Tr @ X.T).T
//         front = y[:, 2] > 0.1            # ProjectParams::default().min_depth
//         u = y[:, 0] / y[:, 2]; v = y[:, 1] / y[:, 2]
//         c = np.floor(u + 0.5); r = np.floor(v + 0.5)
//         ins = front & (c >= 0) & (c < W) & (r >= 0) & (r < H)
//         px = np.unique(r[ins].astype(np.int64) * W + c[ins].astype(np.int64))
//         print(fr, W, H, len(pts), int(front.sum()), int(ins.sum()), len(px),
//               hex(fnv(px.astype('<u4').tobytes())))
//
// With depth > 0 instead of > 0.1 the in-image and pixel counts are the same (frame 000000:
// 20,259 points on 20,209 pixels, the foundation issue's figures); only `in_front` changes.
// The smallest distance of a kept point to a rounding boundary is 7.6e-7 px (frame 000004),
// far above the f64 rounding differences between the two computations.
/// (frame, width, height, points, in front, in image, distinct pixels, FNV-1a of the pixel set).
type Golden = (&'static str, u32, u32, usize, usize, usize, usize, u64);

const GOLDEN: [Golden; 6] = [
    (
        "000000",
        1224,
        370,
        115384,
        59942,
        20259,
        20209,
        0xcf626bdf459423c8,
    ),
    (
        "000001",
        1242,
        375,
        120268,
        60513,
        18608,
        18600,
        0x95a3e55c53b37f20,
    ),
    (
        "000002",
        1242,
        375,
        126891,
        60891,
        20181,
        20164,
        0xe8447df5f7afd177,
    ),
    (
        "000003",
        1242,
        375,
        113110,
        50931,
        18893,
        18863,
        0x40db93bf92c1a70a,
    ),
    (
        "000004",
        1242,
        375,
        115976,
        57955,
        19044,
        19034,
        0x774d5e421ea43d11,
    ),
    (
        "000005",
        1242,
        375,
        125086,
        62145,
        19935,
        19927,
        0x68b31259bd9198c1,
    ),
];

fn project(base: &Path, frame: &str) -> projector::FrameMasks {
    let cloud = autolabel::read_cloud(base.join(format!("velodyne/{frame}.bin"))).unwrap();
    let mut rig = calib::load(&base.join(format!("calib/{frame}.txt"))).unwrap();
    let (w, h) = image::image_dimensions(base.join(format!("image_2/{frame}.png"))).unwrap();
    rig.set_image_size("image_2", w, h).unwrap();
    let cam = rig.get("image_2").unwrap();
    let params = ProjectParams {
        occlusion: false,
        ..Default::default()
    };
    project_frame(&cloud, None, cam, &params).unwrap()
}

#[test]
fn kitti_object_pixels_equal_numpy() {
    let Some(data) = data() else { return };
    let base = data.join("kitti-object/training");
    for (frame, w, h, n, in_front, in_image, distinct, hash) in GOLDEN {
        let m = project(&base, frame);
        assert_eq!((m.width, m.height), (w, h), "{frame}");
        let c = m.counts;
        assert_eq!(
            (c.points, c.in_front, c.in_image),
            (n, in_front, in_image),
            "{frame}"
        );
        assert_eq!(
            (c.kept, c.point_pixels, c.road_pixels),
            (in_image, distinct, 0),
            "{frame}"
        );
        // The exact pixel set, from the mask itself.
        let idx: Vec<u32> = m
            .points
            .as_raw()
            .iter()
            .enumerate()
            .filter(|(_, &v)| v == 255)
            .map(|(i, _)| i as u32)
            .collect();
        assert_eq!(idx.len(), distinct, "{frame}");
        assert_eq!(fnv1a(&idx), hash, "{frame}: pixel set differs from numpy's");
    }
}

#[test]
fn occlusion_filter_drops_a_few_percent_on_kitti() {
    // Not a golden value: a sanity range. Occlusion on frame 000000 must drop some points (the
    // lidar sits 0.27 m behind and 0.08 m above the camera) but far fewer than a tenth.
    let Some(data) = data() else { return };
    let base = data.join("kitti-object/training");
    let cloud = autolabel::read_cloud(base.join("velodyne/000000.bin")).unwrap();
    let mut rig = calib::load(&base.join("calib/000000.txt")).unwrap();
    rig.set_image_size("image_2", 1224, 370).unwrap();
    let m = project_frame(
        &cloud,
        None,
        rig.get("image_2").unwrap(),
        &ProjectParams::default(),
    )
    .unwrap();
    let c = m.counts;
    assert_eq!(c.in_image, 20259);
    assert!(c.occluded > 0 && c.occluded < c.in_image / 10, "{c:?}");
    assert_eq!(c.kept + c.occluded, c.in_image);
}
