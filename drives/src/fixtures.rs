//! Drives of every layout laid out from the real samples of `../shared/data` (KITTI raw
//! 2011_09_26, the nuScenes sample), for tests here and in the binary (feature `fixtures`).
//! The functions panic on any I/O error: they are test scaffolding.

use std::path::{Path, PathBuf};

use crate::mcap::msgs::{self, CameraInfo, Header, Transform};
use crate::OpenOptions;

/// Copy `from` to `to`, creating `to`'s folder.
pub fn copy(from: &Path, to: &Path) {
    std::fs::create_dir_all(to.parent().unwrap()).unwrap();
    std::fs::copy(from, to).unwrap();
}

/// A KITTI raw synced drive, `<tmp>/2011_09_26/2011_09_26_drive_0001_sync`, whose `frames`
/// frames are all the one real frame of `d/kitti-raw` (timestamps 0.1 s apart).
pub fn kitti_raw(d: &Path, tmp: &Path, frames: usize) -> PathBuf {
    let date = tmp.join("2011_09_26");
    for f in [
        "calib_cam_to_cam.txt",
        "calib_velo_to_cam.txt",
        "calib_imu_to_velo.txt",
    ] {
        copy(&d.join("kitti-raw/2011_09_26").join(f), &date.join(f));
    }
    let drive = date.join("2011_09_26_drive_0001_sync");
    let frame = d.join("kitti-raw/2011_09_26/frame");
    let mut stamps = String::new();
    for i in 0..frames {
        let n = format!("{i:010}");
        copy(
            &frame.join("velodyne_front_half.bin"),
            &drive.join(format!("velodyne_points/data/{n}.bin")),
        );
        copy(
            &frame.join("image_02.png"),
            &drive.join(format!("image_02/data/{n}.png")),
        );
        stamps += &format!(
            "2011-09-26 13:02:{:012.9}\n",
            25.964_389_445 + 0.1 * i as f64
        );
    }
    std::fs::write(drive.join("velodyne_points/timestamps.txt"), stamps).unwrap();
    drive
}

/// The KITTI-360 sequence of [`kitti360`].
pub const KITTI360_SEQUENCE: &str = "2013_05_28_drive_0000_sync";

/// A KITTI-360 root, `<tmp>/KITTI-360`, with one sequence of two frames (the KITTI raw frame,
/// its intrinsics as `perspective.txt`), [`C2V`], [`CAM_TO_POSE`] and [`KITTI360_POSES`].
pub fn kitti360(d: &Path, tmp: &Path) -> PathBuf {
    let root = tmp.join("KITTI-360");
    let seq = KITTI360_SEQUENCE;
    let raw = d.join("kitti-raw/2011_09_26");
    // The KITTI raw intrinsics file has the keys of KITTI-360's perspective.txt.
    copy(
        &raw.join("calib_cam_to_cam.txt"),
        &root.join("calibration/perspective.txt"),
    );
    std::fs::write(root.join("calibration/calib_cam_to_velo.txt"), C2V).unwrap();
    std::fs::write(
        root.join("calibration/calib_cam_to_pose.txt"),
        format!("image_00: {CAM_TO_POSE}\n"),
    )
    .unwrap();
    let vel = root.join("data_3d_raw").join(seq).join("velodyne_points");
    for i in 0..2 {
        copy(
            &raw.join("frame/velodyne_front_half.bin"),
            &vel.join(format!("data/000000000{i}.bin")),
        );
        copy(
            &raw.join("frame/image_02.png"),
            &root
                .join("data_2d_raw")
                .join(seq)
                .join(format!("image_00/data_rect/000000000{i}.png")),
        );
    }
    std::fs::write(
        vel.join("timestamps.txt"),
        "2013-05-28 08:46:02.906000000\n2013-05-28 08:46:03.010000000\n",
    )
    .unwrap();
    let poses = root.join("data_poses").join(seq);
    std::fs::create_dir_all(&poses).unwrap();
    std::fs::write(
        poses.join("poses.txt"),
        format!("0 {}\n1 {}\n", KITTI360_POSES[0], KITTI360_POSES[1]),
    )
    .unwrap();
    root
}

/// A nuScenes root, `<tmp>/nuscenes`: the v1.0 tables of `drives/tests/data` and the sample
/// of `d/nuscenes` (one LIDAR_TOP key frame with six cameras).
pub fn nuscenes(d: &Path, tmp: &Path) -> PathBuf {
    let root = tmp.join("nuscenes");
    let tables = Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/nuscenes/v1.0-mini"
    ));
    for e in std::fs::read_dir(tables).unwrap() {
        let p = e.unwrap().path();
        copy(&p, &root.join("v1.0-mini").join(p.file_name().unwrap()));
    }
    for e in std::fs::read_dir(d.join("nuscenes")).unwrap() {
        let p = e.unwrap().path();
        let name = p.file_name().unwrap().to_string_lossy().into_owned();
        if let Some(ch) = name.split("__").nth(1) {
            copy(&p, &root.join("samples").join(ch).join(&name));
        }
    }
    root
}

/// A bag at `bag` holding the KITTI raw frame (see [`write_bag`]): CameraInfo with K of
/// `P_rect_02`, and tf_static base_link -> velodyne 1.7 m up and yawed 10 degrees,
/// base_link -> camera (so the reader must chain them).
pub fn mcap_bag(d: &Path, bag: &Path) -> (autolabel::PointCloud, image::RgbImage) {
    let tmp = bag.parent().unwrap();
    let raw = crate::open(&kitti_raw(d, tmp, 1), &OpenOptions::default()).unwrap();
    let cloud = raw.read_scan(0).unwrap();
    let cam = raw.rig(0).unwrap().get("image_02").unwrap().clone();
    let img = image::open(d.join("kitti-raw/2011_09_26/frame/image_02.png"))
        .unwrap()
        .to_rgb8();
    // T_base_velo: 1.7 m up, yawed 10 degrees; T_base_cam = T_base_velo * T_cam_velo^-1.
    let base_velo = nalgebra::Isometry3::new(
        nalgebra::Vector3::new(0.3, 0.0, 1.7),
        nalgebra::Vector3::z() * 10f64.to_radians(),
    );
    let base_cam = base_velo * crate::poses::isometry(&cam.t_cam_lidar).inverse();
    let tfm = |child: &str, iso: &nalgebra::Isometry3<f64>| {
        let q = iso.rotation.coords;
        Transform {
            parent: "base_link".into(),
            child: child.into(),
            translation: iso.translation.vector.into(),
            rotation_xyzw: [q.x, q.y, q.z, q.w],
        }
    };
    let k = cam.k;
    let bag_content = BagContent {
        cloud: &cloud,
        image: &img,
        k: [
            k[(0, 0)],
            k[(0, 1)],
            k[(0, 2)],
            k[(1, 0)],
            k[(1, 1)],
            k[(1, 2)],
            k[(2, 0)],
            k[(2, 1)],
            k[(2, 2)],
        ],
        tf: [tfm("velodyne", &base_velo), tfm("cam2_optical", &base_cam)],
    };
    write_bag(bag, &bag_content);
    (cloud, img)
}

/// Start of the fixture bags, nanoseconds (the KITTI raw frame's stamp).
pub const BAG_T0_NS: u64 = 1_317_042_145_964_389_445;

/// What [`write_bag`] writes.
pub struct BagContent<'a> {
    /// The scan, written twice.
    pub cloud: &'a autolabel::PointCloud,
    /// The rgb8 image of camera `cam2` (frame `cam2_optical`).
    pub image: &'a image::RgbImage,
    /// The camera's K, row-major (no distortion).
    pub k: [f64; 9],
    /// tf_static: base_link -> velodyne, base_link -> cam2_optical.
    pub tf: [Transform; 2],
}

/// A ROS 2 bag written with the `mcap` crate: `/tf_static` and `/cam2/camera_info` at
/// [`BAG_T0_NS`], the scan on `/velodyne_points` at T0 and T0 + 0.1 s, the image on
/// `/cam2/image_raw` at T0 + 0.02 s.
pub fn write_bag(bag: &Path, c: &BagContent) {
    let mut w =
        mcap::Writer::new(std::io::BufWriter::new(std::fs::File::create(bag).unwrap())).unwrap();
    let mut chan = |topic: &str, schema: &str| {
        let s = w.add_schema(schema, "ros2msg", b"").unwrap();
        w.add_channel(s, topic, "cdr", &Default::default()).unwrap()
    };
    let (tf, ci, pc, im) = (
        chan("/tf_static", msgs::TF_MESSAGE),
        chan("/cam2/camera_info", msgs::CAMERA_INFO),
        chan("/velodyne_points", msgs::POINTCLOUD2),
        chan("/cam2/image_raw", msgs::IMAGE),
    );
    let hdr = |t: u64, f: &str| Header {
        stamp_ns: t,
        frame_id: f.into(),
    };
    let k = c.k;
    let info = CameraInfo {
        header: hdr(BAG_T0_NS, "cam2_optical"),
        width: c.image.width(),
        height: c.image.height(),
        distortion_model: "plumb_bob".into(),
        d: vec![0.0; 5],
        k,
        r: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
        p: [
            k[0], 0.0, k[2], 0.0, 0.0, k[4], k[5], 0.0, 0.0, 0.0, 1.0, 0.0,
        ],
    };
    let t0 = BAG_T0_NS;
    let messages = [
        (tf, t0, msgs::write_tf(&c.tf)),
        (ci, t0, msgs::write_camera_info(&info)),
        (
            pc,
            t0,
            msgs::write_pointcloud2(&hdr(t0, "velodyne"), c.cloud),
        ),
        (
            im,
            t0 + 20_000_000,
            msgs::write_image(&hdr(t0 + 20_000_000, "cam2_optical"), c.image),
        ),
        (
            pc,
            t0 + 100_000_000,
            msgs::write_pointcloud2(&hdr(t0 + 100_000_000, "velodyne"), c.cloud),
        ),
    ];
    for (seq, (ch, t, data)) in messages.iter().enumerate() {
        let h = mcap::records::MessageHeader {
            channel_id: *ch,
            sequence: seq as u32 + 1,
            log_time: *t,
            publish_time: *t,
        };
        w.write_to_known_channel(&h, data).unwrap();
    }
    w.finish().unwrap();
}

/// KITTI-360 `calib_cam_to_velo.txt` of the fixture (make_golden.py uses the same lines).
pub const C2V: &str = "0.0075337445526463135 0.014802486697248993 0.99986200999951302 0.27290342681154151 -0.99997146167539408 0.00072807324572306471 0.007523790233273776 -0.0019692658629497494 -0.00061660204650943276 -0.99989014418582978 0.014807551144296981 -0.072285900515428422";
/// KITTI-360 `calib_cam_to_pose.txt`, `image_00:` line.
pub const CAM_TO_POSE: &str = "0 0 1 1.5 -1 0 0 0 0 -1 0 1";

/// KITTI-360 `data_poses/<seq>/poses.txt` of the fixture, frames 0 and 1 (without the frame
/// number).
pub const KITTI360_POSES: [&str; 2] = [
    "0.95533648912560598 -0.29552020666133955 0 100 0.29552020666133955 0.95533648912560598 0 200 0 0 1 5",
    "0.93937271284737889 -0.34289780745545134 0 102 0.34289780745545134 0.93937271284737889 0 201 0 0 1 5.0999999999999996",
];
