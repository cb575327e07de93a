//! Parameters of the projection stage.

use serde::{Deserialize, Serialize};

use crate::error::ProjectError;

/// Which masks a dilation grows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum DilateTarget {
    /// Only road points are grown (into the road mask and, so the loss sees them, into the
    /// all-points mask); other points stay single pixels.
    #[default]
    Road,
    /// Every kept point is grown into the all-points mask, road points also into the road mask.
    Both,
}

/// Parameters of [`crate::project_frame`]. Every field has a default, so a TOML file names only
/// what it overrides.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ProjectParams {
    /// Minimum depth along the camera's optical axis, metres: points with `depth <= min_depth`
    /// are behind (or too close to) the camera and dropped. Default 0.1 m.
    pub min_depth: f64,
    /// Drop points hidden behind a nearer surface in the camera's view (z-buffer test below).
    /// Default true.
    pub occlusion: bool,
    /// Half-size of the square z-buffer neighbourhood, pixels: a point at pixel `(c, r)` is
    /// compared with the nearest depth among pixels `(c +- R, r +- R)`. Lidar scan lines lie a few
    /// pixels apart in a KITTI image, so a radius that spans about one line gap catches far points
    /// seen between the lines of a near object. Default 3 px.
    pub occlusion_radius_px: u32,
    /// Relative depth gap that counts as "behind": a point of depth `d` is dropped when the
    /// nearest depth `d_min` in its neighbourhood satisfies `d - d_min > ratio * d`. Default 0.1
    /// (10 %: a road point 20 m away is dropped behind anything nearer than 18 m).
    pub occlusion_depth_ratio: f64,
    /// With labels, whether ground points (road, parking, sidewalk, other ground, lane
    /// marking, terrain) fill the z-buffer too. Default false: nearer ground lies below
    /// farther ground in the image and, within the neighbourhood, would drop the far road as
    /// hidden (see the `frame` module docs).
    pub ground_occludes: bool,
    /// Radius of the disk each projected point is grown to, pixels; 0 = no dilation (default).
    pub dilate_radius_px: u32,
    /// Which points the dilation grows (`road` or `both`). Default `road`; has no effect while
    /// `dilate_radius_px` is 0.
    pub dilate: DilateTarget,
    /// Treat SemanticKITTI class 60 (lane marking) as road. The labeller of this tool never
    /// writes 60, so this matters only for ground-truth label files, where lane markings are
    /// painted road. Default true.
    pub lane_marking_is_road: bool,
}

impl Default for ProjectParams {
    fn default() -> Self {
        Self {
            min_depth: 0.1,
            occlusion: true,
            occlusion_radius_px: 3,
            occlusion_depth_ratio: 0.1,
            ground_occludes: false,
            dilate_radius_px: 0,
            dilate: DilateTarget::Road,
            lane_marking_is_road: true,
        }
    }
}

impl ProjectParams {
    /// Check ranges: `min_depth >= 0` and finite, `0 < occlusion_depth_ratio < 1`, radii at most
    /// 64 px.
    pub fn validate(&self) -> Result<(), ProjectError> {
        let bad = |field: &'static str, value: String, expected: &'static str| {
            Err(ProjectError::Params {
                field,
                value,
                expected,
            })
        };
        if !(self.min_depth.is_finite() && self.min_depth >= 0.0) {
            return bad(
                "min_depth",
                self.min_depth.to_string(),
                "a finite depth >= 0 m",
            );
        }
        if !(self.occlusion_depth_ratio > 0.0 && self.occlusion_depth_ratio < 1.0) {
            return bad(
                "occlusion_depth_ratio",
                self.occlusion_depth_ratio.to_string(),
                "a ratio strictly between 0 and 1",
            );
        }
        if self.occlusion_radius_px > 64 {
            return bad(
                "occlusion_radius_px",
                self.occlusion_radius_px.to_string(),
                "at most 64 px",
            );
        }
        if self.dilate_radius_px > 64 {
            return bad(
                "dilate_radius_px",
                self.dilate_radius_px.to_string(),
                "at most 64 px",
            );
        }
        Ok(())
    }

    /// Parse a TOML document (only the fields it overrides) and validate it.
    pub fn from_toml_str(s: &str) -> Result<Self, ProjectError> {
        let p: Self = toml::from_str(s).map_err(|e| ProjectError::Toml(e.to_string()))?;
        p.validate()?;
        Ok(p)
    }

    /// The parameters as a TOML document.
    pub fn to_toml_string(&self) -> String {
        toml::to_string(self).unwrap_or_default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn toml_overrides_only_named_fields_and_round_trips() {
        let p = ProjectParams::from_toml_str("occlusion = false\ndilate = \"both\"\n").unwrap();
        assert!(!p.occlusion);
        assert_eq!(p.dilate, DilateTarget::Both);
        assert_eq!(p.min_depth, 0.1);
        let back = ProjectParams::from_toml_str(&p.to_toml_string()).unwrap();
        assert_eq!(back, p);
    }

    #[test]
    fn validate_rejects_out_of_range() {
        let e = ProjectParams::from_toml_str("occlusion_depth_ratio = 1.5").unwrap_err();
        assert!(e.to_string().contains("occlusion_depth_ratio"), "{e}");
        assert!(ProjectParams::from_toml_str("min_depth = -1.0").is_err());
        assert!(ProjectParams::from_toml_str("no_such_field = 1").is_err());
    }
}
