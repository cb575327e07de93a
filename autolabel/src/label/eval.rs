//! Scoring predicted labels against SemanticKITTI ground truth.
//!
//! - **Ground** (the Patchwork++ 2022 protocol): ground truth 40, 44, 48, 49, 60, 72 is
//!   positive; vegetation (70), unlabelled (0) and outliers (1) are not scored; everything else
//!   is negative. Predicted ground = 40 or 49.
//! - **Road**: ground truth 40 and 60 positive; parking (44), unlabelled (0) and outliers (1)
//!   not scored; everything else negative. Predicted road = 40.
//!
//! Only the low 16 bits (the class) of ground-truth entries count.

use crate::classes::{LANE_MARKING, OTHER_GROUND, OUTLIER, PARKING, ROAD, UNKNOWN, VEGETATION};
use serde::{Deserialize, Serialize};

/// True/false positives and negatives.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Confusion {
    /// True positives.
    pub tp: u64,
    /// False positives.
    pub fp: u64,
    /// False negatives.
    pub fn_: u64,
    /// True negatives.
    pub tn: u64,
}

/// Precision, recall, F1 and IoU, in percent.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Prf {
    /// Precision, percent.
    pub precision: f64,
    /// Recall, percent.
    pub recall: f64,
    /// F1, percent.
    pub f1: f64,
    /// Intersection over union, percent.
    pub iou: f64,
}

impl Confusion {
    /// Add one scored point.
    #[inline]
    pub fn add(&mut self, truth: bool, pred: bool) {
        match (truth, pred) {
            (true, true) => self.tp += 1,
            (false, true) => self.fp += 1,
            (true, false) => self.fn_ += 1,
            (false, false) => self.tn += 1,
        }
    }

    /// Sum of two confusions (pooling).
    pub fn merge(&mut self, o: &Confusion) {
        self.tp += o.tp;
        self.fp += o.fp;
        self.fn_ += o.fn_;
        self.tn += o.tn;
    }

    /// The scores, percent (0 where undefined).
    pub fn prf(&self) -> Prf {
        let (tp, fp, fn_) = (self.tp as f64, self.fp as f64, self.fn_ as f64);
        let div = |a: f64, b: f64| if b > 0.0 { 100.0 * a / b } else { 0.0 };
        Prf {
            precision: div(tp, tp + fp),
            recall: div(tp, tp + fn_),
            f1: div(2.0 * tp, 2.0 * tp + fp + fn_),
            iou: div(tp, tp + fp + fn_),
        }
    }
}

/// Ground and road confusions of one frame or pooled over frames.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Scores {
    /// Ground confusion.
    pub ground: Confusion,
    /// Road confusion.
    pub road: Confusion,
}

/// Why a prediction cannot be scored.
#[derive(Debug, thiserror::Error)]
#[error("prediction has {pred} labels but ground truth has {truth}")]
pub struct LengthMismatch {
    /// Predicted labels.
    pub pred: usize,
    /// Ground-truth labels.
    pub truth: usize,
}

impl Scores {
    /// Score predicted classes against raw ground-truth entries (class in the low 16 bits).
    pub fn score(pred: &[u16], truth: &[u32]) -> Result<Self, LengthMismatch> {
        if pred.len() != truth.len() {
            return Err(LengthMismatch {
                pred: pred.len(),
                truth: truth.len(),
            });
        }
        let mut s = Scores::default();
        for (&p, &t) in pred.iter().zip(truth) {
            let t = crate::classes::class_of(t);
            let pg = p == ROAD || p == OTHER_GROUND;
            if !matches!(t, VEGETATION | UNKNOWN | OUTLIER) {
                s.ground.add(crate::classes::is_ground(t), pg);
            }
            if !matches!(t, PARKING | UNKNOWN | OUTLIER) {
                s.road.add(t == ROAD || t == LANE_MARKING, p == ROAD);
            }
        }
        Ok(s)
    }

    /// Pool another frame's scores into these.
    pub fn merge(&mut self, o: &Scores) {
        self.ground.merge(&o.ground);
        self.road.merge(&o.road);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn protocol_by_hand() {
        // truth:  road, road, sidewalk, veg, parking, car, lane, terrain
        // pred:   40,   49,   40,       40,  40,      49,  0,    49
        let truth = [40u32, 40, 48, 70, 44, 10 | (3 << 16), 60, 72];
        let pred = [40u16, 49, 40, 40, 40, 49, 0, 49];
        let s = Scores::score(&pred, &truth).unwrap();
        // Ground (veg unscored): road tp, road tp, sidewalk tp, parking tp, car fp, lane fn, terrain tp.
        assert_eq!(
            s.ground,
            Confusion {
                tp: 5,
                fp: 1,
                fn_: 1,
                tn: 0
            }
        );
        // Road (parking unscored): road tp, road fn, sidewalk fp, veg fp, car tn, lane fn, terrain tn.
        assert_eq!(
            s.road,
            Confusion {
                tp: 1,
                fp: 2,
                fn_: 2,
                tn: 2
            }
        );
        let r = s.road.prf();
        assert!((r.precision - 100.0 / 3.0).abs() < 1e-9);
        assert!((r.f1 - 200.0 / 6.0).abs() < 1e-9);
        assert!((r.iou - 20.0).abs() < 1e-9);
        assert!(Scores::score(&pred[..3], &truth).is_err());
        // Unlabelled (0) and outlier (1) truth is scored for neither ground nor road.
        let s0 = Scores::score(&[40, 40, 49], &[0, 1, 1 | (7 << 16)]).unwrap();
        assert_eq!(s0.ground, Confusion::default());
        assert_eq!(s0.road, Confusion::default());
    }
}
