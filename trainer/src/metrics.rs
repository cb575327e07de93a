//! Road segmentation scores: intersection over union (per image, then averaged, as the paper
//! reports; and pooled over all pixels), precision and recall.

use serde::{Deserialize, Serialize};

/// Pixel counts of one image (road = positive).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Counts {
    /// Road predicted and road in the ground truth.
    pub tp: u64,
    /// Road predicted, not road in the ground truth.
    pub fp: u64,
    /// Road missed.
    pub fn_: u64,
    /// Correctly not road.
    pub tn: u64,
}

impl Counts {
    /// Counts over the pixels with `valid`, prediction `prob >= threshold`, truth `gt >= 0.5`.
    pub fn of(prob: &[f32], gt: &[f32], valid: &[bool], threshold: f32) -> Self {
        let mut c = Self::default();
        for ((&p, &g), &v) in prob.iter().zip(gt).zip(valid) {
            if !v {
                continue;
            }
            match (p >= threshold, g >= 0.5) {
                (true, true) => c.tp += 1,
                (true, false) => c.fp += 1,
                (false, true) => c.fn_ += 1,
                (false, false) => c.tn += 1,
            }
        }
        c
    }

    /// IoU `tp / (tp + fp + fn)`; `None` when the union is empty.
    pub fn iou(&self) -> Option<f64> {
        let u = self.tp + self.fp + self.fn_;
        (u > 0).then(|| self.tp as f64 / u as f64)
    }

    /// Adds another set of counts to these.
    pub fn add(&mut self, o: &Counts) {
        self.tp += o.tp;
        self.fp += o.fp;
        self.fn_ += o.fn_;
        self.tn += o.tn;
    }
}

/// Scores over a set of images.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Scores {
    /// Mean over images of the per-image IoU (images whose prediction and truth are both empty
    /// are left out). 0 when there is no image.
    pub iou_mean: f64,
    /// IoU of the pooled counts.
    pub iou_pooled: f64,
    /// Pooled precision `tp / (tp + fp)` (0 when nothing is predicted).
    pub precision: f64,
    /// Pooled recall `tp / (tp + fn)` (0 when there is no road).
    pub recall: f64,
    /// Images scored.
    pub images: usize,
    /// Pooled counts.
    pub counts: Counts,
}

/// Scores of per-image counts.
pub fn scores(per_image: &[Counts]) -> Scores {
    let mut total = Counts::default();
    let mut ious = Vec::new();
    for c in per_image {
        total.add(c);
        if let Some(i) = c.iou() {
            ious.push(i);
        }
    }
    let ratio = |a: u64, b: u64| if b == 0 { 0.0 } else { a as f64 / b as f64 };
    Scores {
        iou_mean: if ious.is_empty() {
            0.0
        } else {
            ious.iter().sum::<f64>() / ious.len() as f64
        },
        iou_pooled: total.iou().unwrap_or(0.0),
        precision: ratio(total.tp, total.tp + total.fp),
        recall: ratio(total.tp, total.tp + total.fn_),
        images: per_image.len(),
        counts: total,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn per_image_mean_differs_from_pooled() {
        // Image A: 1 tp, 1 fp -> IoU 0.5 (2 pixels of union); image B: 8 tp, 0 errors -> 1.0.
        // Mean 0.75; pooled 9 / 10 = 0.9.
        let a = Counts {
            tp: 1,
            fp: 1,
            fn_: 0,
            tn: 5,
        };
        let b = Counts {
            tp: 8,
            fp: 0,
            fn_: 0,
            tn: 0,
        };
        let s = scores(&[a, b]);
        assert!((s.iou_mean - 0.75).abs() < 1e-12);
        assert!((s.iou_pooled - 0.9).abs() < 1e-12);
        assert!((s.precision - 0.9).abs() < 1e-12 && (s.recall - 1.0).abs() < 1e-12);
    }

    #[test]
    fn counts_respect_valid_and_threshold() {
        let c = Counts::of(
            &[0.9, 0.4, 0.6, 0.9],
            &[1.0, 1.0, 0.0, 0.0],
            &[true, true, true, false],
            0.5,
        );
        assert_eq!(
            c,
            Counts {
                tp: 1,
                fp: 1,
                fn_: 1,
                tn: 0
            }
        );
    }
}
