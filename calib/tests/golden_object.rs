//! The golden projection check of the KITTI object frames, against numpy.

mod common;
use common::*;

// Golden values from numpy (run with /work/main/.venv/bin/python):
//
// import numpy as np
// from PIL import Image
// D = '/work/shared/data/kitti-object/training'
// def calib(f):
//     d = {}
//     for l in open(f):
//         if ':' in l:
//             k, v = l.split(':', 1); d[k] = np.array([float(x) for x in v.split()])
//     return d
// for i in range(6):
//     c = calib(f'{D}/calib/{i:06d}.txt')
//     P2 = c['P2'].reshape(3, 4); R0 = np.eye(4); R0[:3, :3] = c['R0_rect'].reshape(3, 3)
//     Tr = np.eye(4); Tr[:3] = c['Tr_velo_to_cam'].reshape(3, 4)
//     pts = np.fromfile(f'{D}/velodyne/{i:06d}.bin', dtype=np.float32).reshape(-1, 4)[:, :3]
//     X = np.c_[pts.astype(np.float64), np.ones(len(pts))]
//     z = (R0 @ Tr @ X.T)[2]                  # camera depth
//     uvw = P2 @ R0 @ Tr @ X.T
//     w, h = Image.open(f'{D}/image_2/{i:06d}.png').size
//     col = np.floor(uvw[0] / uvw[2] + 0.5); row = np.floor(uvw[1] / uvw[2] + 0.5)
//     ins = (z > 0) & (col >= 0) & (col < w) & (row >= 0) & (row < h)
//     print(i, w, h, ins.sum(), len(set(zip(col[ins].astype(int), row[ins].astype(int)))))
//
// 0 1224 370 20259 20209
// 1 1242 375 18608 18600
// 2 1242 375 20181 20164
// 3 1242 375 18893 18863
// 4 1242 375 19044 19034
// 5 1242 375 19935 19927
const GOLDEN: [(u32, u32, usize, usize); 6] = [
    (1224, 370, 20259, 20209),
    (1242, 375, 18608, 18600),
    (1242, 375, 20181, 20164),
    (1242, 375, 18893, 18863),
    (1242, 375, 19044, 19034),
    (1242, 375, 19935, 19927),
];

#[test]
fn kitti_object_projection_matches_numpy() {
    let Some(data) = data("kitti_object_projection_matches_numpy") else {
        return;
    };
    let dir = data.join("kitti-object/training");
    for (i, &(w, h, points, pixels)) in GOLDEN.iter().enumerate() {
        let mut rig = calib::load(&dir.join(format!("calib/{i:06}.txt"))).unwrap();
        assert!(
            !rig.get("image_2").unwrap().has_size(),
            "KITTI calib carries no size"
        );
        rig.set_image_size("image_2", w, h).unwrap();
        let cam = rig.get("image_2").unwrap();
        let pts = read_points(&dir.join(format!("velodyne/{i:06}.bin")), 4);
        assert_eq!(
            count_in_image(cam, &pts),
            (points, pixels),
            "frame {i}, Camera::project"
        );
        assert_eq!(
            count_with_projector(cam, &pts),
            (points, pixels),
            "frame {i}, Projector"
        );
    }
}
