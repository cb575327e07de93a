//! [`AccumulateParams`]: the `[accumulate]` section of the label params.

use serde::{Deserialize, Serialize};

use crate::label::LabelError;

/// What a point of the scan gets when its neighbours in the accumulated cloud disagree.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum OnDisagreement {
    /// The label the scan alone gives it (the scan is labelled on its own too).
    Single,
    /// Its own label in the labelling of the accumulated cloud (the label before the vote:
    /// no second labelling).
    #[default]
    Window,
    /// Unknown (0): the trainer ignores it.
    Unknown,
}

/// Labels from neighbouring scans (`label --accumulate K`): see [`crate::accumulate`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AccumulateParams {
    /// Scans before and after each scan brought into its frame (K); 0 labels scan by scan.
    /// Default 0.
    pub scans: usize,
    /// Points of the neighbouring scans nearer than this to the scan's sensor are left out
    /// (the scan alone is dense there), and only the scan's points at least this far are
    /// voted on, metres. Default 15.
    pub min_range_m: f32,
    /// Azimuth bin of the scan's range image for the free-space test, degrees. Default 0.5.
    pub azimuth_bin_deg: f32,
    /// Elevation bin of the range image, degrees. Default 0.5.
    pub elevation_bin_deg: f32,
    /// A neighbouring scan's point is left out as moving when the scan's nearest return
    /// along its direction lies farther than the point by this margin plus the range a flat
    /// road changes by across one elevation bin (`r^2 / mount height * bin`), metres.
    /// Default 0.5.
    pub free_space_margin_m: f32,
    /// Nearest neighbours in the accumulated, labelled cloud that vote on a point's label
    /// (the point itself among them), count. Default 8.
    pub vote_neighbours: usize,
    /// Neighbours farther than this do not vote; a neighbour at distance `d` weighs
    /// `1 - d / radius`, metres; at most 8 x `vote_voxel_m`. Default 0.5.
    pub vote_radius_m: f32,
    /// The scan's points are voted in groups, one per cube of this side (one query at the
    /// group's centroid), metres. Default 0.25.
    pub vote_voxel_m: f32,
    /// Least share of the vote weight the winning label must hold; below it the point gets
    /// `on_disagreement`, share in (0.5, 1]. Default 0.6.
    pub min_agreement: f32,
    /// The label of a point whose neighbours disagree. Default `window` (its own label in
    /// the accumulated labelling; `single` labels each scan a second time, alone; `unknown`
    /// leaves it out of training).
    pub on_disagreement: OnDisagreement,
    /// Shift each neighbour vertically onto the scan's ground (a plane fitted to the height
    /// differences of their lowest points per 1 m column, see [`super::align`]) before
    /// labelling.
    /// Default true.
    pub align_heights: bool,
    /// Lattice spacing of the temporal vote ([`super::temporal`]): every scan's labels are
    /// voted once more by the labels of the scans of its window, in the drive's frame, so that
    /// a place keeps its label from one scan to the next; metres, 0 turns it off.
    /// Default 0.3.
    pub temporal_voxel_m: f32,
    /// Least summed weight of the temporal vote (in scans) at an unknown point for it to take
    /// the vote's label. Default 0.5.
    pub temporal_min_weight: f32,
}

impl Default for AccumulateParams {
    fn default() -> Self {
        Self {
            scans: 0,
            min_range_m: 15.0,
            azimuth_bin_deg: 0.5,
            elevation_bin_deg: 0.5,
            free_space_margin_m: 0.5,
            vote_neighbours: 8,
            vote_radius_m: 0.5,
            vote_voxel_m: 0.25,
            min_agreement: 0.6,
            on_disagreement: OnDisagreement::Window,
            align_heights: true,
            temporal_voxel_m: 0.3,
            temporal_min_weight: 0.5,
        }
    }
}

/// Largest `vote_radius_m / vote_voxel_m`: the sweep then looks at 17 x 17 columns per query.
const MAX_RADIUS_IN_VOXELS: f32 = 8.0;

fn bad(field: &'static str, value: impl ToString, why: &'static str) -> LabelError {
    LabelError::InvalidParam {
        field,
        value: value.to_string(),
        why,
    }
}

impl AccumulateParams {
    /// Check ranges.
    pub fn validate(&self) -> Result<(), LabelError> {
        if self.scans > 50 {
            return Err(bad("accumulate.scans", self.scans, "must be at most 50"));
        }
        let finite_nonneg = |f: &'static str, v: f32| {
            if v.is_finite() && v >= 0.0 {
                Ok(())
            } else {
                Err(bad(f, v, "must be a finite number >= 0"))
            }
        };
        finite_nonneg("accumulate.min_range_m", self.min_range_m)?;
        finite_nonneg("accumulate.free_space_margin_m", self.free_space_margin_m)?;
        finite_nonneg("accumulate.temporal_min_weight", self.temporal_min_weight)?;
        if !(self.temporal_voxel_m == 0.0 || (0.05..=5.0).contains(&self.temporal_voxel_m)) {
            return Err(bad(
                "accumulate.temporal_voxel_m",
                self.temporal_voxel_m,
                "must be 0 (off) or within [0.05, 5] metres",
            ));
        }
        for (f, v) in [
            ("accumulate.azimuth_bin_deg", self.azimuth_bin_deg),
            ("accumulate.elevation_bin_deg", self.elevation_bin_deg),
        ] {
            if !(0.05..=10.0).contains(&v) {
                return Err(bad(f, v, "must be within [0.05, 10] degrees"));
            }
        }
        if !(self.vote_radius_m.is_finite() && self.vote_radius_m > 0.0) {
            return Err(bad(
                "accumulate.vote_radius_m",
                self.vote_radius_m,
                "must be a finite number > 0",
            ));
        }
        if !(self.vote_voxel_m.is_finite() && self.vote_voxel_m > 0.0) {
            return Err(bad(
                "accumulate.vote_voxel_m",
                self.vote_voxel_m,
                "must be a finite number > 0",
            ));
        }
        // The vote's lattice sweep looks at (2 ceil(radius / voxel) + 1)^2 columns per query.
        if self.vote_radius_m > MAX_RADIUS_IN_VOXELS * self.vote_voxel_m {
            return Err(bad(
                "accumulate.vote_radius_m",
                self.vote_radius_m,
                "must be at most 8 x accumulate.vote_voxel_m",
            ));
        }
        if !(1..=64).contains(&self.vote_neighbours) {
            return Err(bad(
                "accumulate.vote_neighbours",
                self.vote_neighbours,
                "must be within 1..=64",
            ));
        }
        if !(self.min_agreement > 0.5 && self.min_agreement <= 1.0) {
            return Err(bad(
                "accumulate.min_agreement",
                self.min_agreement,
                "must be within (0.5, 1]",
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_vote_radius_of_more_than_8_cubes_is_refused_naming_the_field() {
        let ok = AccumulateParams {
            vote_radius_m: 2.0,
            vote_voxel_m: 0.25,
            ..Default::default()
        };
        assert!(ok.validate().is_ok());
        let tiny = AccumulateParams {
            vote_voxel_m: 0.001,
            ..Default::default()
        };
        let e = tiny.validate().unwrap_err().to_string();
        assert!(e.contains("accumulate.vote_radius_m"), "{e}");
        assert!(AccumulateParams::default().validate().is_ok());
    }
}
