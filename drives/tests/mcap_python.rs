//! A ROS 2 bag written by the Python `mcap-ros2-support` package
//! (`tests/data/mcap_python/`, made by `make_bag.py` there; see its README) reads with the
//! points and image it was made from, the calibration numpy computed, and the same as the bag
//! the crate's own writer makes from that data. Needs neither Python nor `../shared`.

use std::path::{Path, PathBuf};

use drives::mcap::msgs::Transform;
use drives::{Drive, ImageData, Layout, OpenOptions, Source};

/// Stamp of the first scan (as make_bag.py writes it).
const T0: u64 = drives::fixtures::BAG_T0_NS;

fn data() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/mcap_python")
}

/// points.bin: float32 x, y, z, intensity per point.
fn points() -> autolabel::PointCloud {
    let b = std::fs::read(data().join("points.bin")).unwrap();
    let v: Vec<f32> = b
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect();
    let col = |k: usize| v.iter().skip(k).step_by(4).copied().collect::<Vec<_>>();
    let mut c = autolabel::PointCloud::from_xyz(col(0), col(1), col(2));
    c.intensity = Some(col(3));
    c
}

fn png() -> image::RgbImage {
    image::open(data().join("image.png")).unwrap().to_rgb8()
}

fn expected() -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(data().join("expected.json")).unwrap()).unwrap()
}

fn f64s(v: &serde_json::Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

/// The Python bag's content written with the `mcap` crate and `drives::mcap::msgs`
/// (`drives::fixtures::write_bag`): the same topics, stamps, frames, K and transforms (from
/// expected.json), points and image.
fn write_rust_bag(bag: &Path) {
    let (cloud, img, e) = (points(), png(), expected());
    let tfm = |child: &str| {
        let v = &e["tf_xyzw"][child];
        let (t, q) = (f64s(&v[0]), f64s(&v[1]));
        Transform {
            parent: "base_link".into(),
            child: child.into(),
            translation: [t[0], t[1], t[2]],
            rotation_xyzw: [q[0], q[1], q[2], q[3]],
        }
    };
    let content = drives::fixtures::BagContent {
        cloud: &cloud,
        image: &img,
        k: f64s(&e["k"]).try_into().unwrap(),
        tf: [tfm("velodyne"), tfm("cam2_optical")],
    };
    drives::fixtures::write_bag(bag, &content);
}

fn pixels(d: &dyn Drive, i: usize) -> image::RgbImage {
    match d.image(i, "cam2").unwrap() {
        ImageData::Pixels(p) => p,
        other => panic!("{other:?}"),
    }
}

#[test]
fn python_bag_reads_its_points_image_and_numpy_calibration() {
    let bag = data().join("python.mcap");
    let size = std::fs::metadata(&bag).unwrap().len();
    assert!(size < 200_000, "python.mcap is {size} bytes");
    assert_eq!(drives::detect(&bag), Some(Layout::Mcap));
    let drive = drives::open(&bag, &OpenOptions::default()).unwrap();
    assert_eq!(drive.layout(), Layout::Mcap);
    assert_eq!(drive.cameras(), vec!["cam2".to_string()]);
    assert_eq!(drive.frames().len(), 2);
    let t: Vec<f64> = drive
        .frames()
        .iter()
        .map(|f| f.timestamp_s.unwrap())
        .collect();
    assert!((t[0] - T0 as f64 * 1e-9).abs() < 1e-6, "{t:?}");
    assert!((t[1] - t[0] - 0.1).abs() < 1e-6, "{t:?}");

    // Points: the 32-byte records (padding after z and ring) give points.bin exactly, and the
    // ring (uint16) and time fields as written.
    let want = points();
    assert_eq!(want.len(), 500);
    for i in 0..2 {
        let got = drive.read_scan(i).unwrap();
        assert_eq!(
            (&got.x, &got.y, &got.z, &got.intensity),
            (&want.x, &want.y, &want.z, &want.intensity),
            "frame {i}"
        );
        let ring: Vec<u16> = (0..500).map(|k| (k % 32) as u16).collect();
        assert_eq!(got.ring.as_ref(), Some(&ring));
        let time: Vec<f32> = (0..500).map(|k| (k as f64 * 1e-4) as f32).collect();
        assert_eq!(got.time.as_ref(), Some(&time));
    }

    // The image 0.02 s after scan 0 belongs to frame 0 only (default gap 0.05 s).
    assert!(matches!(
        drive.frames()[0].image("cam2"),
        Some(Source::Message { .. })
    ));
    assert!(drive.frames()[1].image("cam2").is_none());
    assert!(pixels(drive.as_ref(), 0) == png(), "image pixels differ");

    // Calibration: K of CameraInfo, T_cam_lidar chained through base_link, as numpy has them.
    let e = expected();
    let rig = drive.rig(0).unwrap();
    let cam = rig.get("cam2").unwrap();
    assert_eq!((cam.width, cam.height), (64, 48));
    assert!(cam.distortion.is_none());
    let k = nalgebra::Matrix3::from_row_slice(&f64s(&e["k"]));
    assert!((cam.k - k).abs().max() < 1e-12, "K {}", cam.k);
    let t: Vec<f64> = (0..4).flat_map(|r| f64s(&e["t_cam_lidar"][r])).collect();
    let t = nalgebra::Matrix4::from_row_slice(&t);
    let d = (cam.t_cam_lidar - t).abs().max();
    assert!(
        d < 1e-9,
        "T_cam_lidar off by {d}: {} numpy {t}",
        cam.t_cam_lidar
    );
    let golden = e["golden"].as_array().unwrap();
    assert!(golden.len() >= 8);
    let cloud = drive.read_scan(0).unwrap();
    for g in golden {
        let g: Vec<i64> = g
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_i64().unwrap())
            .collect();
        let p = cloud.xyz(g[0] as usize);
        let pr = cam
            .project([p[0] as f64, p[1] as f64, p[2] as f64], 0.05)
            .unwrap_or_else(|| panic!("point {} not projected", g[0]));
        assert_eq!(pr.pixel(), (g[1], g[2]), "point {}", g[0]);
    }
}

#[test]
fn python_bag_and_rust_bag_of_the_same_data_read_alike() {
    let tmp = tempfile::tempdir().unwrap();
    let rust = tmp.path().join("rust.mcap");
    write_rust_bag(&rust);
    let o = OpenOptions::default();
    let py = drives::open(&data().join("python.mcap"), &o).unwrap();
    let rs = drives::open(&rust, &o).unwrap();
    assert_eq!(rs.layout(), Layout::Mcap);
    assert_eq!(py.cameras(), rs.cameras());
    assert_eq!(py.frames().len(), rs.frames().len());
    for i in 0..py.frames().len() {
        let (fp, fr) = (&py.frames()[i], &rs.frames()[i]);
        assert_eq!(fp.name, fr.name);
        assert_eq!(fp.timestamp_s, fr.timestamp_s);
        assert_eq!(fp.image("cam2").is_some(), fr.image("cam2").is_some());
        let (a, b) = (py.read_scan(i).unwrap(), rs.read_scan(i).unwrap());
        assert_eq!(
            (&a.x, &a.y, &a.z, &a.intensity),
            (&b.x, &b.y, &b.z, &b.intensity),
            "frame {i}"
        );
    }
    assert!(pixels(py.as_ref(), 0) == pixels(rs.as_ref(), 0));
    let (a, b) = (py.rig(0).unwrap(), rs.rig(0).unwrap());
    let (a, b) = (a.get("cam2").unwrap(), b.get("cam2").unwrap());
    assert_eq!((a.width, a.height), (b.width, b.height));
    assert_eq!(a.distortion, b.distortion);
    assert!((a.k - b.k).abs().max() < 1e-9, "{} {}", a.k, b.k);
    let d = (a.t_cam_lidar - b.t_cam_lidar).abs().max();
    assert!(d < 1e-9, "T differs by {d}");
}
