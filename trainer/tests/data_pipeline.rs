//! The dataset reader and augmentation on a tiny synthetic dataset: sparse labels are moved as
//! points (never smeared or lost), negatives go where they should and change with the seed,
//! dense masks and letterbox bars get the right loss mask.

use trainer::augment::AugmentParams;
use trainer::data::{load_item, DataParams, Dataset, Negatives, Supervision};

fn gray(path: &std::path::Path) -> Vec<u8> {
    image::open(path).unwrap().to_luma8().into_raw()
}

fn no_aug() -> AugmentParams {
    AugmentParams {
        enabled: false,
        ..Default::default()
    }
}

#[test]
fn sparse_points_are_moved_not_resampled() {
    let dir = tempfile::tempdir().unwrap();
    trainer::synthetic::write_dataset(dir.path(), 2, 1).unwrap();
    let ds = Dataset::open(dir.path()).unwrap();
    assert_eq!(ds.frames.len(), 2);
    let f = &ds.frames[0];
    let pts = gray(f.points.as_ref().unwrap());
    let road = gray(f.road.as_ref().unwrap());
    let n_pts = pts.iter().filter(|&&v| v > 127).count();
    let n_road = road.iter().filter(|&&v| v > 127).count();
    assert!(n_pts > 100 && n_road > 20, "{n_pts} {n_road}");
    // Letterbox 64x32 onto 128x64 (scale 2): resampling would mark ~4 pixels per point.
    let p = DataParams {
        width: 128,
        height: 64,
        negatives: Negatives::None,
        augment: no_aug(),
        ..Default::default()
    };
    let it = load_item(f, Supervision::Sparse, &p, false, 7).unwrap();
    let marked = it.mask.iter().filter(|&&m| m == 1.0).count();
    let positive = it.target.iter().filter(|&&t| t == 1.0).count();
    assert_eq!((marked, positive), (n_pts, n_road));
    // Each point (x, y) lands at (2x + 0.5, 2y + 0.5) -> pixel (2x + 1, 2y + 1).
    for (i, &v) in pts.iter().enumerate() {
        if v > 127 {
            let (x, y) = (i % 64, i / 64);
            assert_eq!(it.mask[(2 * y + 1) * 128 + 2 * x + 1], 1.0);
        }
    }
    // A horizontal flip keeps every point, mirrored.
    let flip = AugmentParams {
        rotation_deg: 0.0,
        scale_min: 1.0,
        scale_max: 1.0,
        shift: 0.0,
        hflip: 1.0,
        hsv_h: 0.0,
        hsv_s: 0.0,
        hsv_v: 0.0,
        enabled: true,
    };
    let p = DataParams {
        width: 64,
        height: 32,
        negatives: Negatives::None,
        augment: flip,
        ..Default::default()
    };
    let it = load_item(f, Supervision::Sparse, &p, true, 7).unwrap();
    for (i, &v) in pts.iter().enumerate() {
        let (x, y) = (i % 64, i / 64);
        let j = y * 64 + (63 - x);
        assert_eq!(it.mask[j], if v > 127 { 1.0 } else { 0.0 });
        assert_eq!(it.target[j], if road[i] > 127 { 1.0 } else { 0.0 });
    }
    // Under a random rotation/scale/shift no point is doubled: at most one mask pixel per point.
    let p = DataParams {
        width: 64,
        height: 32,
        negatives: Negatives::None,
        ..Default::default()
    };
    for seed in 0..5 {
        let it = load_item(f, Supervision::Sparse, &p, true, seed).unwrap();
        let marked = it.mask.iter().filter(|&&m| m == 1.0).count();
        assert!(
            marked <= n_pts && marked > n_pts / 3,
            "seed {seed}: {marked} of {n_pts}"
        );
    }
}

#[test]
fn negatives_top_half_fresh_per_seed() {
    let dir = tempfile::tempdir().unwrap();
    trainer::synthetic::write_dataset(dir.path(), 1, 2).unwrap();
    let ds = Dataset::open(dir.path()).unwrap();
    let f = &ds.frames[0];
    let pts = gray(f.points.as_ref().unwrap());
    let p = DataParams {
        width: 64,
        height: 32,
        augment: no_aug(),
        ..Default::default()
    };
    let a = load_item(f, Supervision::Sparse, &p, false, 1).unwrap();
    let b = load_item(f, Supervision::Sparse, &p, false, 2).unwrap();
    let negatives = |it: &trainer::data::Item| -> Vec<usize> {
        (0..64 * 32)
            .filter(|&i| it.mask[i] == 1.0 && pts[i] <= 127)
            .collect()
    };
    let (na, nb) = (negatives(&a), negatives(&b));
    // All in the top 16 rows, about 5% of the 1024 top-half pixels minus points (binomial sd ~7).
    assert!(na.iter().chain(&nb).all(|&i| i / 64 < 16));
    assert!(na.len() > 20 && na.len() < 85, "{}", na.len());
    assert_ne!(na, nb, "negatives must be redrawn with a new seed");
    assert!(na.iter().all(|&i| a.target[i] == 0.0));
    // Above-horizon: only above each column's highest point.
    let p = DataParams {
        negatives: Negatives::AboveHorizon,
        negative_prob: 1.0,
        ..p
    };
    let c = load_item(f, Supervision::Sparse, &p, false, 3).unwrap();
    for x in 0..64 {
        let top = (0..32).find(|&y| pts[y * 64 + x] > 127).unwrap_or(0);
        for y in 0..32 {
            let i = y * 64 + x;
            if pts[i] <= 127 {
                assert_eq!(
                    c.mask[i],
                    if y < top { 1.0 } else { 0.0 },
                    "x {x} y {y} top {top}"
                );
            }
        }
    }
}

#[test]
fn dense_mask_excludes_letterbox_bars() {
    let dir = tempfile::tempdir().unwrap();
    trainer::synthetic::write_dataset(dir.path(), 1, 3).unwrap();
    let ds = Dataset::open(dir.path()).unwrap();
    let f = &ds.frames[0];
    let gt = gray(f.gt.as_ref().unwrap());
    // 64x32 onto 64x64: 16-row bars above and below.
    let p = DataParams {
        width: 64,
        height: 64,
        augment: no_aug(),
        ..Default::default()
    };
    let it = load_item(f, Supervision::Dense, &p, false, 0).unwrap();
    for y in 0..64 {
        for x in 0..64 {
            let i = y * 64 + x;
            let inside = (16..48).contains(&y);
            assert_eq!(it.mask[i], inside as u8 as f32, "row {y}");
            if inside {
                assert_eq!(it.target[i], (gt[(y - 16) * 64 + x] > 127) as u8 as f32);
            }
        }
    }
}

#[test]
fn void_pixels_of_a_dense_mask_are_not_trained_or_scored() {
    // A gt mask with a void band (128, e.g. a parking bay) in rows 8..12: a dense sample masks
    // those pixels out; the evaluation's reader gives NaN there, so they are not scored.
    let dir = tempfile::tempdir().unwrap();
    trainer::synthetic::write_dataset(dir.path(), 1, 3).unwrap();
    let ds = Dataset::open(dir.path()).unwrap();
    let f = &ds.frames[0];
    let gpath = f.gt.as_ref().unwrap();
    let mut g = image::open(gpath).unwrap().to_luma8();
    for y in 8..12 {
        for x in 0..64 {
            g.put_pixel(x, y, image::Luma([128]));
        }
    }
    g.save(gpath).unwrap();
    let p = DataParams {
        width: 64,
        height: 32,
        augment: no_aug(),
        ..Default::default()
    };
    let it = load_item(f, Supervision::Dense, &p, false, 0).unwrap();
    for y in 0..32 {
        for x in 0..64 {
            let i = y * 64 + x;
            assert_eq!(it.mask[i], (!(8..12).contains(&y)) as u8 as f32, "row {y}");
        }
    }
    let gt = trainer::eval::read_gt(gpath, (64, 32)).unwrap();
    assert_eq!(gt.iter().filter(|v| v.is_nan()).count(), 4 * 64);
    assert!(gt.iter().all(|&v| v.is_nan() || v == 0.0 || v == 1.0));
    // The three bands of a grey mask value.
    use trainer::data::gt_value;
    assert_eq!(
        [0u8, 63, 64, 128, 191, 192, 255].map(gt_value),
        [
            Some(false),
            Some(false),
            None,
            None,
            None,
            Some(true),
            Some(true)
        ]
    );
}

#[test]
fn mask_size_mismatch_names_the_file() {
    let dir = tempfile::tempdir().unwrap();
    trainer::synthetic::write_dataset(dir.path(), 1, 4).unwrap();
    let bad = dir.path().join("points/000000_image_2.png");
    image::GrayImage::new(10, 10).save(&bad).unwrap();
    let ds = Dataset::open(dir.path()).unwrap();
    let p = DataParams {
        width: 64,
        height: 32,
        ..Default::default()
    };
    let e = load_item(&ds.frames[0], Supervision::Sparse, &p, false, 0)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("points/000000_image_2.png") && e.contains("(10, 10)"),
        "{e}"
    );
}

#[test]
fn manifest_split_is_honoured() {
    let dir = tempfile::tempdir().unwrap();
    trainer::synthetic::write_dataset(dir.path(), 6, 5).unwrap();
    // Without splits in the manifest: a seeded 1/3 of the gt frames (all six have gt).
    let ds = Dataset::open(dir.path()).unwrap();
    let (train, val) = ds.split(1.0 / 3.0, 0);
    assert_eq!((train.len(), val.len()), (4, 2));
    assert_eq!(
        ds.split(1.0 / 3.0, 0),
        (train, val),
        "same seed, same split"
    );
    // The projector's manifest marks frames 1 and 4 as val.
    let samples: Vec<String> = (0..6)
        .map(|i| {
            format!(
                r#"{{"name": "{i:06}_image_2", "split": "{}"}}"#,
                if i % 3 == 1 { "val" } else { "train" }
            )
        })
        .collect();
    std::fs::write(
        dir.path().join("manifest.json"),
        format!(r#"{{"samples": [{}]}}"#, samples.join(",")),
    )
    .unwrap();
    let ds = Dataset::open(dir.path()).unwrap();
    assert_eq!(ds.split(0.2, 0), (vec![0, 2, 3, 5], vec![1, 4]));
    // A broken manifest is an error naming it.
    std::fs::write(dir.path().join("manifest.json"), "{").unwrap();
    let e = Dataset::open(dir.path()).unwrap_err().to_string();
    assert!(
        e.contains("manifest.json") && e.contains("invalid JSON"),
        "{e}"
    );
}
