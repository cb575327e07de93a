//! Sanity checks of a projected dataset: results that say the projection is useless (a
//! wrong or inverted `Tr`, a translation far off, images of another size than the
//! calibration's) are named, so that they never pass in silence.

use super::manifest::SampleRecord;

/// A named warning about one sample (a frame in one camera).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum SampleWarning {
    /// Points in the scan, none in the image.
    NoPointsInImage {
        /// The sample.
        sample: String,
        /// Points in front of the camera.
        in_front: usize,
    },
    /// Fewer than 2 % of the points in front of the camera fall in the image (an image
    /// size or intrinsics that do not match the images).
    FewPointsInImage {
        /// The sample.
        sample: String,
        /// Points in the image.
        in_image: usize,
        /// Points in front of the camera.
        in_front: usize,
    },
    /// Many labelled points in the image, none of them road (a lidar-to-camera transform
    /// that points the camera away from the road).
    NoRoadInImage {
        /// The sample.
        sample: String,
        /// Points kept in the image.
        kept: usize,
    },
}

impl std::fmt::Display for SampleWarning {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::NoPointsInImage { sample, in_front } => write!(
                f,
                "{sample}: no point falls in the image ({in_front} in front of the camera; check the calibration's Tr and intrinsics)"
            ),
            Self::FewPointsInImage { sample, in_image, in_front } => write!(
                f,
                "{sample}: only {in_image} of {in_front} points in front of the camera fall in the image (does the image size match the calibration?)"
            ),
            Self::NoRoadInImage { sample, kept } => write!(
                f,
                "{sample}: {kept} labelled points in the image, none of them road (is Tr inverted?)"
            ),
        }
    }
}

/// Points kept in an image above which no road at all is implausible.
const ROAD_EXPECTED_ABOVE: usize = 2000;

/// The warnings of every sample.
pub fn warnings(samples: &[SampleRecord]) -> Vec<SampleWarning> {
    let mut w = Vec::new();
    for s in samples {
        let c = &s.counts;
        let sample = s.name.clone();
        if c.points > 0 && c.in_image == 0 {
            w.push(SampleWarning::NoPointsInImage {
                sample,
                in_front: c.in_front,
            });
        } else if c.in_image * 50 < c.in_front {
            w.push(SampleWarning::FewPointsInImage {
                sample,
                in_image: c.in_image,
                in_front: c.in_front,
            });
        } else if c.kept > ROAD_EXPECTED_ABOVE && c.road_points == 0 {
            w.push(SampleWarning::NoRoadInImage {
                sample,
                kept: c.kept,
            });
        }
    }
    w
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frame::FrameCounts;

    fn rec(in_front: usize, in_image: usize, kept: usize, road: usize) -> SampleRecord {
        SampleRecord {
            frame: "000000".into(),
            camera: "image_2".into(),
            name: "000000_image_2".into(),
            width: 1241,
            height: 376,
            image: String::new(),
            road: String::new(),
            points: String::new(),
            gt: None,
            overlay: String::new(),
            split: "train".into(),
            evocargo: false,
            accumulated: 0,
            accumulated_from_m: 0.0,
            counts: FrameCounts {
                points: 120_000,
                in_front,
                in_image,
                kept,
                road_points: road,
                ..Default::default()
            },
            road_points_on_gt: None,
        }
    }

    #[test]
    fn useless_projections_are_named() {
        assert!(warnings(&[rec(60_000, 18_000, 17_000, 6_000)]).is_empty());
        let w = warnings(&[
            rec(60_000, 0, 0, 0),
            rec(0, 0, 0, 0),
            rec(60_000, 1_030, 1_000, 200),
            rec(60_000, 29_000, 28_000, 0),
        ]);
        assert!(matches!(w[0], SampleWarning::NoPointsInImage { .. }));
        assert!(matches!(
            w[1],
            SampleWarning::NoPointsInImage { in_front: 0, .. }
        ));
        let few = SampleWarning::FewPointsInImage {
            sample: "000000_image_2".into(),
            in_image: 1_030,
            in_front: 60_000,
        };
        assert_eq!(w[2], few);
        assert!(matches!(
            w[3],
            SampleWarning::NoRoadInImage { kept: 28_000, .. }
        ));
        assert!(w[3].to_string().contains("000000_image_2"));
        assert_eq!(w.len(), 4);
    }
}
