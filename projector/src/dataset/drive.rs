//! Finding the frames, labels, calibration, images and dense masks of a drive.
//!
//! A drive is a folder in KITTI layout: `velodyne/<frame>.bin` (or any scan format
//! [`autolabel::read_cloud`] reads), one image folder per camera named like the camera
//! (`image_2/<frame>.png`, `image_3/...`; `.png`, `.jpg` or `.jpeg`). SemanticKITTI sequence
//! folders (`sequences/00`) and simulated drives (`OUT/sequences/00`) have this layout as they
//! are. Dense 2D road masks are picked up when present:
//! - `gt_road/<frame>.png` (the simulator's masks, for camera `image_2`), or
//!   `gt_road_<camera>/<frame>.png` for any camera: by luma, road 192-255, not road 0-63,
//!   void (not scored) 64-191 (the simulator writes 255 / 0 / 128, void on parking bays);
//! - KITTI road `gt_image_2/<prefix>_road_<number>.png` for frame `<prefix>_<number>` (e.g.
//!   `um_road_000000.png` for `um_000000`; likewise `gt_image_3`): road where the pixel is
//!   magenta (255, 0, 255), not road where red (255, 0, 0), void (KITTI's "don't care")
//!   anywhere else (black).
//!
//! Decoded masks hold 255 road, 0 not road and 128 void (`gt/` of the dataset).

use std::path::{Path, PathBuf};

use image::{GrayImage, Luma};

pub use drives::CalibSource;

/// The dense road mask of `frame` for `camera` in the drive folder `root`, when it has one
/// (see the module docs).
pub fn gt_path(root: &Path, camera: &str, frame: &str) -> Option<(PathBuf, GtKind)> {
    let own = root
        .join(format!("gt_road_{camera}"))
        .join(format!("{frame}.png"));
    if own.is_file() {
        return Some((own, GtKind::Gray));
    }
    if camera == "image_2" {
        let sim = root.join("gt_road").join(format!("{frame}.png"));
        if sim.is_file() {
            return Some((sim, GtKind::Gray));
        }
    }
    let suffix = camera.strip_prefix("image_")?;
    let (prefix, number) = frame.split_once('_')?;
    let road = root
        .join(format!("gt_image_{suffix}"))
        .join(format!("{prefix}_road_{number}.png"));
    road.is_file().then_some((road, GtKind::KittiRoad))
}

/// How a dense mask file encodes road.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GtKind {
    /// Grey (or colour, taken as luma): road 192-255, not road 0-63, void 64-191.
    Gray,
    /// KITTI road: road magenta (255, 0, 255), not road red (255, 0, 0), void otherwise.
    KittiRoad,
}

/// Value of a road pixel in a decoded mask.
pub const GT_ROAD: u8 = 255;
/// Value of a not-road pixel in a decoded mask.
pub const GT_NOT_ROAD: u8 = 0;
/// Value of a void (not scored, not trained) pixel in a decoded mask.
pub const GT_VOID: u8 = 128;

/// Decode a dense mask into [`GT_ROAD`], [`GT_NOT_ROAD`] and [`GT_VOID`].
pub fn read_gt(path: &Path, kind: GtKind) -> Result<GrayImage, image::ImageError> {
    let img = image::open(path)?;
    Ok(match kind {
        GtKind::Gray => {
            let g = img.to_luma8();
            GrayImage::from_fn(g.width(), g.height(), |x, y| {
                Luma([match g.get_pixel(x, y)[0] {
                    192..=255 => GT_ROAD,
                    0..=63 => GT_NOT_ROAD,
                    _ => GT_VOID,
                }])
            })
        }
        GtKind::KittiRoad => {
            let c = img.to_rgb8();
            GrayImage::from_fn(c.width(), c.height(), |x, y| {
                Luma([match c.get_pixel(x, y).0 {
                    [255, 0, 255] => GT_ROAD,
                    [255, 0, 0] => GT_NOT_ROAD,
                    _ => GT_VOID,
                }])
            })
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kitti_road_gt_is_magenta() {
        let d = std::path::PathBuf::from(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../shared/data/kitti-road/training/gt_image_2/um_road_000000.png"
        ));
        if !d.is_file() {
            eprintln!("skipped: ../shared/data not found");
            return;
        }
        let m = read_gt(&d, GtKind::KittiRoad).unwrap();
        let road = m.as_raw().iter().filter(|&&v| v == 255).count();
        // numpy: (np.array(Image.open(p).convert('RGB')) == [255, 0, 255]).all(-1).sum() == 61316
        assert_eq!(road, GOLDEN_UM_000000_ROAD);
        // numpy: (np.array(Image.open(p).convert('RGB')) == [0, 0, 0]).all(-1).sum() == 5470,
        // the "don't care" pixels, and 398964 red ones.
        let void = m.as_raw().iter().filter(|&&v| v == GT_VOID).count();
        let not_road = m.as_raw().iter().filter(|&&v| v == GT_NOT_ROAD).count();
        assert_eq!((void, not_road), (5470, 398964));
    }

    #[test]
    fn grey_masks_have_three_bands() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("m.png");
        GrayImage::from_raw(6, 1, vec![0, 63, 64, 128, 191, 192])
            .unwrap()
            .save(&p)
            .unwrap();
        let m = read_gt(&p, GtKind::Gray).unwrap();
        assert_eq!(
            m.as_raw(),
            &vec![GT_NOT_ROAD, GT_NOT_ROAD, GT_VOID, GT_VOID, GT_VOID, GT_ROAD]
        );
    }

    /// Road pixels of `kitti-road/training/gt_image_2/um_road_000000.png` (numpy, see above).
    const GOLDEN_UM_000000_ROAD: usize = 61316;
}
