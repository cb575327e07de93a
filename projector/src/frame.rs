//! One scan into one camera: the road mask, the all-points mask and their statistics.
//!
//! # What lands where
//! 1. Every point is transformed into the camera; points with depth `<= min_depth` are
//!    "behind" (not counted as in front).
//! 2. Points in front whose pixel (the `calib` convention, `(floor(u+0.5), floor(v+0.5))`) is
//!    inside the image are "in image".
//! 3. Occlusion (when on): all in-image points, whatever their label (unknown points are real
//!    surfaces too) except ground points when the scan has labels (see below and
//!    [`ProjectParams::ground_occludes`]), fill a z-buffer holding the
//!    smallest depth per pixel. A point of depth `d` is
//!    dropped when the smallest depth `d_min` within the square of radius
//!    [`ProjectParams::occlusion_radius_px`] around its pixel satisfies
//!    `d - d_min > occlusion_depth_ratio * d`: something clearly nearer covers that part of the
//!    view, so the camera most likely sees that, not the point (the lidar sits elsewhere and
//!    sees beneath vehicles and behind poles).
//!
//!    Limitation: a slanted surface can hide itself. A flat road seen from height `h` with focal
//!    length `f` puts the road at depth `d` about `f h / d` rows below the horizon, so a nearer
//!    road point up to `R + 0.5` rows lower is nearer by the fraction `(R + 0.5) / (f h / d + R + 0.5)`;
//!    when that exceeds the ratio the far road point is dropped although it is visible. With
//!    `R = 3`, ratio 0.1, this starts at `d ~ 0.1 f h / (3.5 * 0.9)`, about 39 m on KITTI
//!    (`f h ~ 1223 px m`), but there only if a lidar ring lies within `R` rows (KITTI's rings lie
//!    about 5 px apart), so on KITTI-sized images little is lost; on small images it is most of
//!    the far road (at 320x96, `f h ~ 307 px m`, road beyond about 10 m). So by default ground
//!    points (road, parking, sidewalk, other ground, lane marking, terrain) do not fill the
//!    z-buffer when labels are given: the ground seen from above never hides the ground
//!    beyond it (short of a crest), while vehicles, poles and walls still hide what is behind
//!    them. Without labels every point fills it.
//! 4. Of the remaining points, those labelled unknown (class 0) go to neither mask; the loss
//!    ignores them. Road points (class 40, and 60 lane marking when
//!    [`ProjectParams::lane_marking_is_road`]) go to both masks; every other labelled point to
//!    the all-points mask only. Without labels every point goes to the all-points mask and none
//!    is road. A pixel hit by a road point and by a non-road point is road.
//! 5. Optional dilation grows points into disks (see [`crate::DilateTarget`]); a dilated road disk
//!    never covers a pixel that a non-road point hit directly.

use autolabel::classes::{class_of, is_ground};
use autolabel::PointCloud;
use calib::Camera;
use image::GrayImage;
use serde::{Deserialize, Serialize};

use crate::error::ProjectError;
use crate::params::ProjectParams;

/// SemanticKITTI road.
const ROAD: u16 = autolabel::classes::ROAD;
/// SemanticKITTI lane marking.
const LANE_MARKING: u16 = autolabel::classes::LANE_MARKING;
/// SemanticKITTI unlabelled.
const UNKNOWN: u16 = autolabel::classes::UNKNOWN;

/// A kept point (in the image, not occluded, not unknown) and where it fell.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointPixel {
    /// Index of the point in the scan.
    pub index: u32,
    /// Column, pixels.
    pub col: u32,
    /// Row, pixels.
    pub row: u32,
    /// Depth along the optical axis, metres.
    pub depth: f32,
    /// SemanticKITTI class (low 16 bits of the label), `None` when no labels were given.
    pub class: Option<u16>,
    /// True when the point counts as road.
    pub road: bool,
}

/// Per-frame statistics (point counts unless named pixels).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct FrameCounts {
    /// Points in the scan (with the neighbours' below, when projected with them).
    pub points: usize,
    /// Ground points of neighbouring scans projected with the scan
    /// ([`crate::dataset::Neighbours`]); 0 for a scan alone.
    #[serde(default)]
    pub neighbour_points: usize,
    /// Neighbouring scans left out (no scan, labels or pose).
    #[serde(default)]
    pub neighbours_missing: usize,
    /// Points with depth greater than `min_depth` (for a camera with distortion, also within
    /// the radius where its distortion polynomial is valid; see `calib::Distortion`).
    pub in_front: usize,
    /// Points in front whose pixel lies inside the image.
    pub in_image: usize,
    /// In-image points dropped by the occlusion filter (0 when it is off).
    pub occluded: usize,
    /// Visible points left out because their label is unknown (class 0).
    pub unknown_skipped: usize,
    /// Points in the masks: `in_image - occluded - unknown_skipped`.
    pub kept: usize,
    /// Kept points that are road.
    pub road_points: usize,
    /// Pixels set in the road mask (after dilation).
    pub road_pixels: usize,
    /// Pixels set in the all-points mask (after dilation).
    pub point_pixels: usize,
}

/// The result of projecting one scan into one camera.
#[derive(Debug, Clone)]
pub struct FrameMasks {
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// 255 where a road point fell, else 0.
    pub road: GrayImage,
    /// 255 where any kept point fell (road or not), else 0: the loss mask.
    pub points: GrayImage,
    /// Every kept point, in scan order.
    pub pixels: Vec<PointPixel>,
    /// Statistics.
    pub counts: FrameCounts,
}

/// Project `cloud` (with optional per-point SemanticKITTI `labels`) into `camera`.
///
/// `camera.width` and `camera.height` must be set (a calibration without image size gets it from
/// the image first). Errors: parameters out of range, a label array whose length differs from
/// the scan, a camera without image size, an inconsistent cloud.
pub fn project_frame(
    cloud: &PointCloud,
    labels: Option<&[u32]>,
    camera: &Camera,
    params: &ProjectParams,
) -> Result<FrameMasks, ProjectError> {
    params.validate()?;
    if !cloud.is_consistent() {
        return Err(ProjectError::InconsistentCloud);
    }
    let n = cloud.len();
    if let Some(l) = labels {
        if l.len() != n {
            return Err(ProjectError::LabelCount {
                labels: l.len(),
                points: n,
            });
        }
    }
    if camera.width == 0 || camera.height == 0 {
        return Err(ProjectError::NoImageSize {
            camera: camera.name.clone(),
        });
    }
    let (w, h) = (camera.width, camera.height);
    let proj = camera.projector().with_min_depth(params.min_depth);
    let (wf, hf) = (w as f64, h as f64);

    // Pass 1: project everything, keep the in-image hits.
    let mut hits: Vec<(u32, f32, u32)> = Vec::with_capacity(n / 4 + 16);
    let mut in_front = 0usize;
    let (xs, ys, zs) = (&cloud.x[..n], &cloud.y[..n], &cloud.z[..n]);
    for i in 0..n {
        let Some(p) = proj.project([xs[i], ys[i], zs[i]]) else {
            continue;
        };
        in_front += 1;
        let (col, row) = ((p.u + 0.5).floor(), (p.v + 0.5).floor());
        // Compared in f64 so huge or NaN coordinates never reach the integer cast.
        if col >= 0.0 && row >= 0.0 && col < wf && row < hf {
            hits.push((row as u32 * w + col as u32, p.depth as f32, i as u32));
        }
    }
    let in_image = hits.len();

    // Pass 2: occlusion.
    let visible = if params.occlusion {
        // Which hits fill the z-buffer: all, or (with labels) all but the ground's.
        let occluder: Vec<bool> = match labels {
            Some(l) if !params.ground_occludes => hits
                .iter()
                .map(|&(_, _, i)| !is_ground(class_of(l[i as usize])))
                .collect(),
            _ => vec![true; hits.len()],
        };
        visible_after_zbuffer(
            &hits,
            &occluder,
            w,
            h,
            params.occlusion_radius_px,
            params.occlusion_depth_ratio,
        )
    } else {
        vec![true; hits.len()]
    };

    // Pass 3: classes and masks.
    let mut road = GrayImage::new(w, h);
    let mut points = GrayImage::new(w, h);
    let mut pixels = Vec::with_capacity(hits.len());
    let (mut occluded, mut unknown, mut road_points) = (0usize, 0usize, 0usize);
    {
        let road_buf: &mut [u8] = &mut road;
        let pts_buf: &mut [u8] = &mut points;
        for (&(pix, depth, i), &vis) in hits.iter().zip(&visible) {
            if !vis {
                occluded += 1;
                continue;
            }
            let class = labels.map(|l| class_of(l[i as usize]));
            if class == Some(UNKNOWN) {
                unknown += 1;
                continue;
            }
            let is_road = matches!(class, Some(c) if c == ROAD || (c == LANE_MARKING && params.lane_marking_is_road));
            pts_buf[pix as usize] = 255;
            if is_road {
                road_buf[pix as usize] = 255;
                road_points += 1;
            }
            pixels.push(PointPixel {
                index: i,
                col: pix % w,
                row: pix / w,
                depth,
                class,
                road: is_road,
            });
        }
    }
    if params.dilate_radius_px > 0 {
        crate::dilate::dilate(
            &mut road,
            &mut points,
            &pixels,
            params.dilate_radius_px,
            params.dilate,
        );
    }
    let count = |m: &GrayImage| m.as_raw().iter().filter(|&&v| v != 0).count();
    let counts = FrameCounts {
        points: n,
        neighbour_points: 0,
        neighbours_missing: 0,
        in_front,
        in_image,
        occluded,
        unknown_skipped: unknown,
        kept: pixels.len(),
        road_points,
        road_pixels: count(&road),
        point_pixels: count(&points),
    };
    Ok(FrameMasks {
        width: w,
        height: h,
        road,
        points,
        pixels,
        counts,
    })
}

/// The z-buffer test of the module docs: `true` for each hit that is not occluded (only the
/// hits with `occluder` set fill the z-buffer).
fn visible_after_zbuffer(
    hits: &[(u32, f32, u32)],
    occluder: &[bool],
    w: u32,
    h: u32,
    radius: u32,
    ratio: f64,
) -> Vec<bool> {
    let (wu, hu) = (w as usize, h as usize);
    let mut zbuf = vec![f32::INFINITY; wu * hu];
    for (&(pix, d, _), _) in hits.iter().zip(occluder).filter(|(_, &o)| o) {
        let z = &mut zbuf[pix as usize];
        if d < *z {
            *z = d;
        }
    }
    let r = radius as usize;
    let keep = (1.0 - ratio) as f32;
    hits.iter()
        .map(|&(pix, d, _)| {
            let (col, row) = (pix as usize % wu, pix as usize / wu);
            let (c0, c1) = (col.saturating_sub(r), (col + r).min(wu - 1));
            let (r0, r1) = (row.saturating_sub(r), (row + r).min(hu - 1));
            let limit = d * keep;
            // Occluded when some neighbour is nearer than (1 - ratio) * d.
            !(r0..=r1).any(|rr| zbuf[rr * wu + c0..=rr * wu + c1].iter().any(|&z| z < limit))
        })
        .collect()
}
