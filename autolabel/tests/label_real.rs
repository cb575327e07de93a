//! The labeller on real SemanticKITTI scans (`../shared/data/semantickitti/sequences/00`,
//! frames 000000-000002 with ground truth): the accuracy floors, mount estimation
//! under a tilted scan, and parallel against serial labelling.

use autolabel::io::{kitti, labels};
use autolabel::label::{LabelParams, Labeller, Scores};
use autolabel::PointCloud;
use rayon::prelude::*;

const SEQ: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../shared/data/semantickitti/sequences/00"
);
const FRAMES: [&str; 3] = ["000000", "000001", "000002"];

fn frames() -> Option<Vec<(PointCloud, Vec<u32>)>> {
    if !std::path::Path::new(SEQ).is_dir() {
        eprintln!("skipped: ../shared/data not found");
        return None;
    }
    Some(
        FRAMES
            .iter()
            .map(|f| {
                let c = kitti::read_bin(format!("{SEQ}/velodyne/{f}.bin")).unwrap();
                let l = labels::read_labels(format!("{SEQ}/labels/{f}.label")).unwrap();
                (c, l)
            })
            .collect(),
    )
}

fn pooled(lab: &Labeller, frames: &[(PointCloud, Vec<u32>)], xyz_only: bool) -> Scores {
    let mut s = Scores::default();
    for (c, l) in frames {
        let mut c = c.clone();
        if xyz_only {
            c.intensity = None;
        }
        let r = lab.label(&c).unwrap();
        s.merge(&Scores::score(&r.labels, l).unwrap());
    }
    s
}

#[test]
fn ground_f1_floor_and_road_f1_floor() {
    let Some(fr) = frames() else { return };
    let s = pooled(&Labeller::new(LabelParams::default()).unwrap(), &fr, false);
    let (g, r) = (s.ground.prf(), s.road.prf());
    assert!(g.f1 >= 99.0, "ground F1 {:.2} < 99.0 ({g:?})", g.f1);
    assert!(r.f1 >= 90.0, "road F1 {:.2} < 90.0 ({r:?})", r.f1);
}

#[test]
fn road_precision_floor() {
    let Some(fr) = frames() else { return };
    let r = pooled(&Labeller::new(LabelParams::default()).unwrap(), &fr, false)
        .road
        .prf();
    assert!(
        r.precision >= 93.0,
        "road precision {:.2} < 93.0 ({r:?})",
        r.precision
    );
}

#[test]
fn xyz_only_road_floor() {
    let Some(fr) = frames() else { return };
    let r = pooled(&Labeller::new(LabelParams::default()).unwrap(), &fr, true)
        .road
        .prf();
    eprintln!("xyz-only road {r:?}");
    assert!(r.f1 >= 88.0, "xyz-only road F1 {:.2} < 88.0 ({r:?})", r.f1);
}

#[test]
fn xyz_only_keeps_ground_and_beats_ground_as_road() {
    // Without intensity the ground is unchanged and the road is still far better than taking
    // all ground as road (what Patchwork++ and LineFit give: road F1 about 64).
    let Some(fr) = frames() else { return };
    let s = pooled(&Labeller::new(LabelParams::default()).unwrap(), &fr, true);
    assert!(s.ground.prf().f1 >= 99.0, "{:?}", s.ground.prf());
    assert!(s.road.prf().f1 >= 70.0, "{:?}", s.road.prf());
}

/// Rotate a cloud: p' = Rx(roll) * Ry(pitch) * p (a sensor tilted by pitch then roll).
fn tilt(c: &PointCloud, pitch_deg: f32, roll_deg: f32) -> PointCloud {
    let (sp, cp) = pitch_deg.to_radians().sin_cos();
    let (sr, cr) = roll_deg.to_radians().sin_cos();
    let mut out = c.clone();
    for i in 0..c.len() {
        let (x, y, z) = (c.x[i], c.y[i], c.z[i]);
        // Ry(pitch)
        let (x1, y1, z1) = (cp * x + sp * z, y, -sp * x + cp * z);
        // Rx(roll)
        out.x[i] = x1;
        out.y[i] = cr * y1 - sr * z1;
        out.z[i] = sr * y1 + cr * z1;
    }
    out
}

#[test]
fn tilted_scan_gets_the_same_labels_with_mount_estimation() {
    let Some(fr) = frames() else { return };
    let mut p = LabelParams::default();
    p.mount.estimate = true;
    // A rotated copy of a scan is not what a tilted sensor records: its beams are no longer
    // cones about the copy's z axis, so the beam levelling's elevation slices (sensor frame)
    // would mix beams (98.6 % agreement with it on); a real tilted sensor's beams stay cones
    // in its own frame. This test is about the mount, so the levelling is off, and the copy
    // is labelled with its points' elevations in the sensor frame that recorded them (the
    // original's: they tell which cells' points lie on one ring).
    p.beams.level_intensity = false;
    let lab = Labeller::new(p).unwrap();
    for (c, gt) in &fr {
        let a = lab.label(c).unwrap();
        let t = tilt(c, 5.0, 3.0);
        let elevation: Vec<f32> = (0..c.len())
            .map(|i| autolabel::label::beams::elevation_tangent(c.xyz(i)))
            .collect();
        let b = lab.label_sources(&t, &[], Some(&elevation)).unwrap();
        let same = a
            .labels
            .iter()
            .zip(&b.labels)
            .filter(|(x, y)| x == y)
            .count();
        let frac = same as f64 / c.len() as f64;
        let mut m = std::collections::BTreeMap::new();
        for (x, y) in a.labels.iter().zip(&b.labels) {
            if x != y {
                *m.entry((*x, *y)).or_insert(0) += 1;
            }
        }
        eprintln!("changes {m:?}");
        // The two levellings differ by a few hundredths of a degree, which moves a few points
        // of some cells across the ground band's edge; where such a cell's points lie on one
        // ring its scatter along the ring (`CellStats::res_z`) moves with them and the road's
        // growth may stop a cell earlier or later. Measured on frames 0-2: 99.53 / 98.51 /
        // 99.06 % of labels agree (99.82 / 99.71 / 99.38 % with the smoothness test off),
        // road F1 95.37 / 94.59 / 93.02 for the scan and 95.63 / 95.40 / 93.07 for its copy.
        // So: 98 % of labels, and the road as good within 1 F1 point (the bound the mount
        // tests use).
        assert!(
            frac >= 0.98,
            "only {:.4} of labels agree; mounts {:?} vs {:?}",
            frac,
            a.mount,
            b.mount
        );
        let road = |l: &[u16]| Scores::score(l, gt).unwrap().road.prf().f1;
        let (ra, rb) = (road(&a.labels), road(&b.labels));
        assert!(
            rb >= ra - 1.0,
            "road F1 {ra:.2} on the scan, {rb:.2} on its tilted copy"
        );
        assert!(b.mount.estimated);
        // The estimate of the tilted scan is about 5 / 3 degrees further from level.
        assert!(
            (b.mount.height_m - a.mount.height_m).abs() < 0.05,
            "{:?} {:?}",
            a.mount,
            b.mount
        );
        // And estimation keeps the floors' accuracy on the original scan.
        let s = Scores::score(&a.labels, gt).unwrap();
        assert!(s.ground.prf().f1 >= 98.5, "{:?}", s.ground.prf());
    }
}

#[test]
fn parallel_labelling_equals_serial() {
    let Some(fr) = frames() else { return };
    let lab = Labeller::new(LabelParams::default()).unwrap();
    let serial: Vec<Vec<u16>> = fr
        .iter()
        .map(|(c, _)| lab.label(c).unwrap().labels)
        .collect();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    let parallel: Vec<Vec<u16>> = pool.install(|| {
        fr.par_iter()
            .map(|(c, _)| lab.label(c).unwrap().labels)
            .collect()
    });
    assert_eq!(serial, parallel);
    // One label per input point (frame 000000 has 124,668 points, per the data README).
    assert_eq!(serial[0].len(), 124_668);
}
