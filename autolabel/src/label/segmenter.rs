//! The interface of a labelling method: a scan in, one SemanticKITTI class per point out
//! (road 40, other ground 49, not ground 99, unknown 0), with the mount it used, its counts
//! and timings. [`super::Labeller`] is the default method; another one implements this trait
//! and is scored by the same tools (`eval-labels`, `scripts/label_matrix.sh`).

use super::params::LabelError;
use super::result::LabelResult;
use crate::PointCloud;

/// A lidar road / ground segmenter.
pub trait Segmenter: Sync {
    /// Short name of the method, as written in outputs.
    fn name(&self) -> &'static str;
    /// Label one scan.
    fn segment(&self, cloud: &PointCloud) -> Result<LabelResult, LabelError>;
}

impl Segmenter for super::Labeller {
    fn name(&self) -> &'static str {
        "roadlabel"
    }

    fn segment(&self, cloud: &PointCloud) -> Result<LabelResult, LabelError> {
        self.label(cloud)
    }
}
