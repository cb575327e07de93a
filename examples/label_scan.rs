//! Label one lidar scan with the library API and score it against its SemanticKITTI labels.
//!
//! ```sh
//! cargo run --release --example label_scan -- tests/data/seq/velodyne/000000.bin tests/data/seq/labels/000000.label
//! ```
//!
//! The same work as `roadlabel label` + `roadlabel eval-labels`, without the CLI: read the scan,
//! build a `Labeller` from a sensor preset, label, count the classes and score road and ground.

use autolabel::label::{presets, Labeller, Scores};
use std::path::PathBuf;

fn main() -> anyhow::Result<()> {
    let mut args = std::env::args().skip(1);
    let scan = PathBuf::from(
        args.next()
            .unwrap_or_else(|| "tests/data/seq/velodyne/000000.bin".into()),
    );
    let labels = args.next().map(PathBuf::from);

    let cloud = autolabel::io::read_cloud(&scan)?;
    let labeller = Labeller::new(presets::preset("hdl-64e")?)?;
    let result = labeller.label(&cloud)?;
    let s = &result.stats;
    println!(
        "{}: {} points: {} road, {} other ground, {} not ground, {} unknown; sensor height {:.2} m",
        scan.display(),
        s.points,
        s.road,
        s.other_ground,
        s.not_ground,
        s.unknown,
        result.mount.height_m
    );
    if let Some(l) = labels {
        let gt = autolabel::io::labels::read_labels_for(&l, &scan, cloud.len())?;
        let scores = Scores::score(&result.labels, &gt)?;
        for (what, c) in [("ground", &scores.ground), ("road", &scores.road)] {
            let p = c.prf();
            println!(
                "{what}: precision {:.2} recall {:.2} F1 {:.2} IoU {:.2} (%)",
                p.precision, p.recall, p.f1, p.iou
            );
        }
    }
    Ok(())
}
